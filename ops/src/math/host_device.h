// The headers of src/math/ hold the per-pixel arithmetic of the ops, shared by every
// backend: header-only, no ATen, callable from host code and from CUDA device code.
// MVCNET_HOST_DEVICE marks their functions __host__ __device__ under a CUDA compiler
// (nvcc, clang -x cuda: both define __CUDACC__) and expands to nothing otherwise.
//
// Results are bit-identical across backends only where the compilers evaluate the same
// operations: nvcc contracts a * b + c into an FMA unless told --fmad=false, while the
// portable CPU kernels are compiled without FMA.
#pragma once

// ::floor and ::fabs (float and double overloads in the global namespace): the spellings
// that CUDA's math headers declare for device code as well.
#include <math.h>

#ifdef __CUDACC__
#define MVCNET_HOST_DEVICE __host__ __device__
#else
#define MVCNET_HOST_DEVICE
#endif

namespace mvcnet::ops::detail {

// Neither infinite nor NaN (what std::isfinite computes).
MVCNET_HOST_DEVICE inline bool is_finite(double x) {
#ifdef __CUDA_ARCH__
  return ::isfinite(x);
#else
  return __builtin_isfinite(x);
#endif
}

}  // namespace mvcnet::ops::detail
