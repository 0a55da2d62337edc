// Pixel <-> normalised grid coordinates with align_corners=True semantics, the same
// formulas as ATen's grid_sampler (so our ops and grid_sampler_2d agree bit for bit
// on the interpolation weights).
#pragma once

#include <cstdint>

#include "host_device.h"

namespace mvcnet::ops::detail {

// Grid value written where a pixel is invalid: outside [-1, 1], so grid_sampler_2d
// with zero padding also returns 0 there.
constexpr double kInvalidGrid = -2.0;

template <typename T>
MVCNET_HOST_DEVICE inline T normalize_coord(T pixel, int64_t size) {
  return size > 1 ? pixel * T(2) / T(size - 1) - T(1) : T(0);
}

template <typename T>
MVCNET_HOST_DEVICE inline T unnormalize_coord(T coord, int64_t size) {
  return (coord + T(1)) / T(2) * T(size - 1);
}

}  // namespace mvcnet::ops::detail
