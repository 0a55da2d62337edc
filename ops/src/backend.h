// Which devices have kernels in this build. The autograd kernels call this before
// redispatching, so a tensor on a device without a backend gets an error that names
// the argument instead of the dispatcher's generic "could not run" message.
#pragma once

#include "checks.h"

namespace mvcnet::ops::detail {

inline void check_backend(const char* op, const char* name, const at::Tensor& t) {
  check_cpu(op, name, t);  // add CUDA here when src/cuda/ kernels exist
}

}  // namespace mvcnet::ops::detail
