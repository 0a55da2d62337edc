// view_max_pool and its backward on CUDA: one thread per output element, the CPU
// kernel's rule (the first valid view, then a larger value or the first NaN; 0 and -1
// where no view is valid). The backward writes every view's element (no atomics).
// NCHW views; channels-last inputs are made contiguous first and the outputs follow
// the input's layout.
#include <torch/library.h>

#include "../checks.h"
#include "../composite/composite.h"
#include "../cpu/route.h"
#include "../view_max_pool.h"
#include "launch.cuh"

namespace mvcnet::ops::cuda {
namespace {

template <typename scalar_t>
__global__ void view_max_kernel(const scalar_t* __restrict__ f, const bool* __restrict__ m,
                                int64_t V, int64_t B, int64_t C, int64_t HW,
                                scalar_t* __restrict__ out, int64_t* __restrict__ idx) {
  const int64_t n = B * C * HW, view_stride = B * C * HW, mask_stride = B * HW;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / (C * HW), p = i % HW;
    scalar_t top = 0;
    int64_t win = -1;
    for (int64_t v = 0; v < V; ++v) {
      const scalar_t x = f[v * view_stride + i];
      if (m[v * mask_stride + b * HW + p] && (win < 0 || x > top || (isnan(x) && !isnan(top))))
        top = x, win = v;
    }
    out[i] = top;
    idx[i] = win;
  }
}

template <typename scalar_t>
__global__ void view_max_backward_kernel(const scalar_t* __restrict__ g,
                                         const int64_t* __restrict__ idx, int64_t V, int64_t N,
                                         scalar_t* __restrict__ out) {
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < N;
       i += int64_t(blockDim.x) * gridDim.x)
    for (int64_t v = 0; v < V; ++v) out[v * N + i] = idx[i] == v ? g[i] : scalar_t(0);
}

std::tuple<at::Tensor, at::Tensor> view_max_pool_cuda(const at::Tensor& feats_in,
                                                      const at::Tensor& valid_in) {
  detail::check_view_max_pool_args(feats_in, valid_in);
  detail::check_view_max_pool_devices(feats_in, valid_in);
  const c10::cuda::CUDAGuard guard(feats_in.device());
  const bool nhwc = detail::views_channels_last(feats_in);
  auto feats = feats_in.contiguous();
  auto valid = valid_in.contiguous();
  const int64_t V = feats.size(0), B = feats.size(1), C = feats.size(2);
  const int64_t HW = feats.size(3) * feats.size(4);
  auto pooled = at::empty({B, C, feats.size(3), feats.size(4)}, feats.options());
  auto index = at::empty(pooled.sizes(), feats.options().dtype(at::kLong));
  if (pooled.numel() > 0) {
    if (V == 0) {
      pooled.zero_();
      index.fill_(-1);
    } else {
      AT_DISPATCH_FLOATING_TYPES(feats.scalar_type(), "view_max_pool_cuda", [&] {
        view_max_kernel<scalar_t><<<blocks_for(pooled.numel()), kThreads, 0, stream()>>>(
            feats.data_ptr<scalar_t>(), valid.data_ptr<bool>(), V, B, C, HW,
            pooled.data_ptr<scalar_t>(), index.data_ptr<int64_t>());
      });
      check_launch("mvcnet::view_max_pool");
    }
  }
  if (nhwc)
    return {pooled.contiguous(at::MemoryFormat::ChannelsLast),
            index.contiguous(at::MemoryFormat::ChannelsLast)};
  return {pooled, index};
}

at::Tensor view_max_pool_backward_cuda(const at::Tensor& grad_in, const at::Tensor& index_in,
                                       int64_t V) {
  // Out-of-range indices are refused on CPU tensors only (detail's rule: checking here
  // would synchronise the GPU on every backward); this kernel compares, never indexes,
  // so such an index gets no gradient.
  detail::check_view_max_pool_backward_args(grad_in, index_in, V);
  detail::check_same_device("mvcnet::_view_max_pool_backward", "view_index", index_in,
                            "grad_pooled", grad_in);
  const c10::cuda::CUDAGuard guard(grad_in.device());
  // The CPU kernel's layout: channels-last views where the forward pass's were.
  const bool nhwc =
      !index_in.is_contiguous() && index_in.is_contiguous(at::MemoryFormat::ChannelsLast);
  auto g = grad_in.contiguous();
  auto index = index_in.contiguous();
  const auto& z = g.sizes();
  auto grad = at::empty({V, z[0], z[1], z[2], z[3]}, g.options());
  if (grad.numel() == 0) return grad;
  AT_DISPATCH_FLOATING_TYPES(g.scalar_type(), "view_max_pool_backward_cuda", [&] {
    view_max_backward_kernel<scalar_t><<<blocks_for(g.numel()), kThreads, 0, stream()>>>(
        g.data_ptr<scalar_t>(), index.data_ptr<int64_t>(), V, g.numel(), grad.data_ptr<scalar_t>());
  });
  check_launch("mvcnet::_view_max_pool_backward");
  return nhwc ? grad.permute({0, 1, 3, 4, 2}).contiguous().permute({0, 1, 4, 2, 3}) : grad;
}

}  // namespace
}  // namespace mvcnet::ops::cuda

// MVCNET_OPS_COMPOSITE=1 sends CUDA tensors to the composite path as well (the
// comparisons of scripts/gpu_check.sh): the router of the CPU kernels.
TORCH_LIBRARY_IMPL(mvcnet, CUDA, m) {
  using mvcnet::ops::detail::CpuRoute;
  m.impl("view_max_pool", &CpuRoute<&mvcnet::ops::cuda::view_max_pool_cuda,
                                    &mvcnet::ops::composite::view_max_pool>::call);
  m.impl("_view_max_pool_backward",
         &CpuRoute<&mvcnet::ops::cuda::view_max_pool_backward_cuda,
                   &mvcnet::ops::composite::view_max_pool_backward>::call);
}
