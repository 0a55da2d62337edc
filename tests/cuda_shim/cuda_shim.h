// A host-compiler stand-in for the CUDA language, for scripts/check_cuda_sources.sh: it
// lets g++ parse and type-check ops/src/cuda/*.cu where no CUDA toolkit is installed (the
// kernels' launches are rewritten as plain calls). It checks that the sources compile
// against this LibTorch and the shared math; it runs nothing on a GPU.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

// __CUDACC__ stays undefined: LibTorch's headers would reach for CUDA's own (thrust) under it.
#define __global__
#define __device__
#define __host__

struct mvcnet_shim_dim3 {
  unsigned int x = 0, y = 0, z = 0;
};
inline mvcnet_shim_dim3 blockIdx, blockDim, threadIdx, gridDim;

template <typename T>
inline T atomicAdd(T* address, T value) {
  const T old = *address;
  *address = old + value;
  return old;
}
using std::isnan;
using std::max;
using std::min;
