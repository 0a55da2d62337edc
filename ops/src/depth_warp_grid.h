#pragma once

#include <ATen/ATen.h>

#include <vector>

#include "math/depth_projection.h"

namespace mvcnet::ops::detail {

// Shapes, dtypes and scalar arguments, called by the autograd kernel and by every
// backend kernel (which InferenceMode reaches directly). Values of the small pose and
// intrinsics tensors are checked by projections(), which every backend calls.
void check_depth_warp_grid_args(const at::Tensor& depth_key, const at::Tensor& T_src_key,
                                const at::Tensor& K_key, const at::Tensor& K_src,
                                int64_t src_height, int64_t src_width,
                                const c10::optional<at::Tensor>& depth_src, double occlusion_tol);

// Devices (backend.h): every tensor on depth_key's device, one with a backend. Called
// by the autograd kernel only, after check_depth_warp_grid_args.
void check_depth_warp_grid_devices(const at::Tensor& depth_key, const at::Tensor& T_src_key,
                                   const at::Tensor& K_key, const at::Tensor& K_src,
                                   const c10::optional<at::Tensor>& depth_src);

// The projection of every batch element (math/depth_projection.h), after checking the
// values of T_src_key (finite, last row [0 0 0 1]) and of K_key and K_src (finite, last
// row [0 0 1], invertible); errors name the argument and the batch element. Reads the
// matrices on the host: one copy of 41 numbers per batch element from their device.
std::vector<Projection> projections(const at::Tensor& T_src_key, const at::Tensor& K_key,
                                    const at::Tensor& K_src);

}  // namespace mvcnet::ops::detail
