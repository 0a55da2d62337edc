// Size arithmetic that cannot overflow for any sizes the checks let through.
#pragma once

#include <cstdint>

#include "host_device.h"

namespace mvcnet::ops::detail {

// ceil(a / b) for a >= 0, b > 0; (a + b - 1) / b would overflow for b near INT64_MAX.
MVCNET_HOST_DEVICE inline int64_t ceil_div(int64_t a, int64_t b) {
  return a == 0 ? 0 : (a - 1) / b + 1;
}

}  // namespace mvcnet::ops::detail
