// What every CUDA kernel file shares: the launch shape of an element-wise kernel over n
// items, on the current stream of the tensors' device, and the launch check.
#pragma once

#include <ATen/ATen.h>
#include <ATen/cuda/CUDAContext.h>
#include <c10/cuda/CUDAGuard.h>

#include <cstdint>

namespace mvcnet::ops::cuda {

constexpr int kThreads = 256;

inline unsigned int blocks_for(int64_t n) {
  // Grid-stride loops cover what 65535 * 1024 blocks do not.
  const int64_t b = (n + kThreads - 1) / kThreads;
  return static_cast<unsigned int>(b < 1 ? 1 : (b > (int64_t(1) << 30) ? (int64_t(1) << 30) : b));
}

inline cudaStream_t stream() { return at::cuda::getCurrentCUDAStream(); }

// atomicAdd, also for double below sm_60 (where the hardware has none): a compare-and-swap
// loop there, the same sums.
template <typename T>
__device__ inline void atomic_add(T* address, T value) {
  atomicAdd(address, value);
}
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ < 600
template <>
__device__ inline void atomic_add(double* address, double value) {
  auto* bits = reinterpret_cast<unsigned long long*>(address);
  unsigned long long old = *bits, assumed;
  do {
    assumed = old;
    old = atomicCAS(
        bits, assumed,
        __double_as_longlong(value + __longlong_as_double(static_cast<long long>(assumed))));
  } while (assumed != old);
}
#endif

inline void check_launch(const char* op) {
  const cudaError_t e = cudaGetLastError();
  TORCH_CHECK(e == cudaSuccess, op, ": CUDA kernel launch failed: ", cudaGetErrorString(e));
}

}  // namespace mvcnet::ops::cuda
