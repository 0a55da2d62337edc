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

inline void check_launch(const char* op) {
  const cudaError_t e = cudaGetLastError();
  TORCH_CHECK(e == cudaSuccess, op, ": CUDA kernel launch failed: ", cudaGetErrorString(e));
}

}  // namespace mvcnet::ops::cuda
