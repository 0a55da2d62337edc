// pool_grid and its backward on CUDA: one thread per coarse cell / per fine cell, the
// CPU kernel's loops (ceil mode, all-valid rule, -2 where invalid). No atomics.
#include <torch/library.h>

#include "../composite/composite.h"
#include "../cpu/route.h"
#include "../math/block_pooling.h"
#include "../math/grid_math.h"
#include "../math/size_math.h"
#include "../pool_grid.h"
#include "launch.cuh"

namespace mvcnet::ops::cuda {
namespace {

template <typename scalar_t>
__global__ void pool_grid_kernel(const scalar_t* __restrict__ g, const bool* __restrict__ v,
                                 int64_t B, int64_t H, int64_t W, int64_t f, int64_t Hc, int64_t Wc,
                                 scalar_t* __restrict__ og, bool* __restrict__ ov) {
  const int64_t n = B * Hc * Wc;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / (Hc * Wc), yc = (i / Wc) % Hc, xc = i % Wc;
    ov[i] = detail::pool_grid_cell(g, v, b, H, W, f, yc, xc, og + 2 * i);
  }
}

template <typename scalar_t>
__global__ void pool_grid_backward_kernel(const scalar_t* __restrict__ g,
                                          const bool* __restrict__ v, int64_t B, int64_t H,
                                          int64_t W, int64_t f, int64_t Hc, int64_t Wc,
                                          scalar_t* __restrict__ out) {
  const int64_t n = B * H * W;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / (H * W), y = (i / W) % H, x = i % W;
    const int64_t c = (b * Hc + y / f) * Wc + x / f;
    const scalar_t s = detail::pool_grid_share<scalar_t>(v[c], H, W, f, y, x);
    out[2 * i] = g[2 * c] * s;
    out[2 * i + 1] = g[2 * c + 1] * s;
  }
}

std::tuple<at::Tensor, at::Tensor> pool_grid_cuda(const at::Tensor& grid_in,
                                                  const at::Tensor& valid_in, int64_t f) {
  detail::check_pool_grid_args(grid_in, valid_in, f);
  detail::check_pool_grid_devices(grid_in, valid_in);
  const c10::cuda::CUDAGuard guard(grid_in.device());
  auto grid = grid_in.contiguous();
  auto valid = valid_in.contiguous();
  const int64_t B = grid.size(0), H = grid.size(1), W = grid.size(2);
  const int64_t Hc = detail::ceil_div(H, f), Wc = detail::ceil_div(W, f);
  auto out = at::empty({B, Hc, Wc, 2}, grid.options());
  auto out_valid = at::empty({B, Hc, Wc}, valid.options());
  if (out_valid.numel() == 0) return {out, out_valid};
  AT_DISPATCH_FLOATING_TYPES(grid.scalar_type(), "pool_grid_cuda", [&] {
    pool_grid_kernel<scalar_t><<<blocks_for(out_valid.numel()), kThreads, 0, stream()>>>(
        grid.data_ptr<scalar_t>(), valid.data_ptr<bool>(), B, H, W, f, Hc, Wc,
        out.data_ptr<scalar_t>(), out_valid.data_ptr<bool>());
  });
  check_launch("mvcnet::pool_grid");
  return {out, out_valid};
}

at::Tensor pool_grid_backward_cuda(const at::Tensor& grad_coarse_in,
                                   const at::Tensor& valid_coarse_in, int64_t H, int64_t W,
                                   int64_t f) {
  detail::check_pool_grid_backward_args(grad_coarse_in, valid_coarse_in, H, W, f);
  detail::check_pool_grid_devices(grad_coarse_in, valid_coarse_in);
  const c10::cuda::CUDAGuard guard(grad_coarse_in.device());
  auto gc = grad_coarse_in.contiguous();
  auto vc = valid_coarse_in.contiguous();
  const int64_t B = gc.size(0), Hc = gc.size(1), Wc = gc.size(2);
  auto grad = at::empty({B, H, W, 2}, gc.options());
  if (grad.numel() == 0) return grad;
  AT_DISPATCH_FLOATING_TYPES(gc.scalar_type(), "pool_grid_backward_cuda", [&] {
    pool_grid_backward_kernel<scalar_t><<<blocks_for(B * H * W), kThreads, 0, stream()>>>(
        gc.data_ptr<scalar_t>(), vc.data_ptr<bool>(), B, H, W, f, Hc, Wc,
        grad.data_ptr<scalar_t>());
  });
  check_launch("mvcnet::_pool_grid_backward");
  return grad;
}

}  // namespace
}  // namespace mvcnet::ops::cuda

// MVCNET_OPS_COMPOSITE=1 sends CUDA tensors to the composite path as well (the
// comparisons of scripts/gpu_check.sh): the router of the CPU kernels.
TORCH_LIBRARY_IMPL(mvcnet, CUDA, m) {
  using mvcnet::ops::detail::CpuRoute;
  m.impl("pool_grid",
         &CpuRoute<&mvcnet::ops::cuda::pool_grid_cuda, &mvcnet::ops::composite::pool_grid>::call);
  m.impl("_pool_grid_backward", &CpuRoute<&mvcnet::ops::cuda::pool_grid_backward_cuda,
                                          &mvcnet::ops::composite::pool_grid_backward>::call);
}
