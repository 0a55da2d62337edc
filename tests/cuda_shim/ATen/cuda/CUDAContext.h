// Stand-in (scripts/check_cuda_sources.sh): the declarations the kernels use.
#pragma once
#include <c10/core/Device.h>
using cudaStream_t = void*;
enum cudaError_t { cudaSuccess = 0 };
inline cudaError_t cudaGetLastError() { return cudaSuccess; }
inline const char* cudaGetErrorString(cudaError_t) { return ""; }
#define AT_CUDA_CHECK(x) (void)(x)
namespace at::cuda {
struct CUDAStream {
  operator cudaStream_t() const { return nullptr; }
};
inline CUDAStream getCurrentCUDAStream() { return {}; }
}  // namespace at::cuda
