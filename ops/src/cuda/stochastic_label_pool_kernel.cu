// stochastic_label_pool on CUDA: one thread per coarse cell, the CPU kernel's draw
// (splitmix64 of the key xor the cell index, math/counter_hash.h), so a seed gives the
// same labels on the GPU as on the CPU, whatever the launch shape.
#include <torch/library.h>

#include "../composite/composite.h"
#include "../cpu/route.h"
#include "../math/block_pooling.h"
#include "../math/counter_hash.h"
#include "../math/size_math.h"
#include "../stochastic_label_pool.h"
#include "launch.cuh"

namespace mvcnet::ops::cuda {
namespace {

__global__ void label_pool_kernel(const int64_t* __restrict__ in, int64_t B, int64_t H, int64_t W,
                                  int64_t f, int64_t Hc, int64_t Wc, int64_t void_label,
                                  uint64_t key, int64_t* __restrict__ out) {
  const int64_t n = B * Hc * Wc;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / (Hc * Wc), yc = (i / Wc) % Hc, xc = i % Wc;
    out[i] = detail::label_pool_cell(in + b * H * W, H, W, f, yc, xc, void_label, key, i);
  }
}

at::Tensor stochastic_label_pool_cuda(const at::Tensor& labels_in, int64_t f, int64_t void_label,
                                      int64_t seed) {
  detail::check_stochastic_label_pool_args(labels_in, f, seed);
  detail::check_stochastic_label_pool_devices(labels_in);
  const c10::cuda::CUDAGuard guard(labels_in.device());
  auto labels = labels_in.contiguous();
  const int64_t B = labels.size(0), H = labels.size(1), W = labels.size(2);
  const int64_t Hc = detail::ceil_div(H, f), Wc = detail::ceil_div(W, f);
  auto out = at::empty({B, Hc, Wc}, labels.options());
  if (out.numel() == 0) return out;
  const uint64_t key = detail::label_pool_key(seed);  // the CPU generator for seed -1
  label_pool_kernel<<<blocks_for(out.numel()), kThreads, 0, stream()>>>(
      labels.data_ptr<int64_t>(), B, H, W, f, Hc, Wc, void_label, key, out.data_ptr<int64_t>());
  check_launch("mvcnet::stochastic_label_pool");
  return out;
}

}  // namespace
}  // namespace mvcnet::ops::cuda

// MVCNET_OPS_COMPOSITE=1 sends CUDA tensors to the composite path as well (the
// comparisons of scripts/gpu_check.sh): the router of the CPU kernels.
TORCH_LIBRARY_IMPL(mvcnet, CUDA, m) {
  using mvcnet::ops::detail::CpuRoute;
  m.impl("stochastic_label_pool", &CpuRoute<&mvcnet::ops::cuda::stochastic_label_pool_cuda,
                                            &mvcnet::ops::composite::stochastic_label_pool>::call);
}
