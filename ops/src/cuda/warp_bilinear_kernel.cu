// warp_bilinear and its backward on CUDA, grid_sampler_2d's taps (bilinear, zeros,
// align_corners=True) as math/bilinear_taps.h computes them for the CPU: a point reads
// the source inside (-1, Ws) x (-1, Hs), its top-left tap is the floor, taps outside
// read 0; interior points (all four taps inside, a source of at least 2x2) are
// interpolated with the CPU kernel's lerps, border points as weighted sums.
//
// Forward and d/d grid: one thread per output pixel and channel / per output pixel (no
// atomics: deterministic). d/d src scatters with atomicAdd, as ATen's grid_sampler_2d
// backward does: each element of grad_src is the same sum of at most 4 terms per output
// pixel tapping it, added in an order that may change from run to run, so it can differ
// between runs by the rounding of that sum (at most (n - 1) * eps * sum |terms| for n
// terms), never by more. NCHW; channels-last inputs are made contiguous first.
#include <torch/library.h>

#include "../checks.h"
#include "../composite/composite.h"
#include "../cpu/route.h"
#include "../math/grid_math.h"
#include "../warp_bilinear.h"
#include "launch.cuh"

namespace mvcnet::ops::cuda {
namespace {

template <typename scalar_t>
struct Taps {
  bool inside = false, interior = false;
  int64_t x0 = 0, y0 = 0;
  scalar_t e = 0, s = 0;  // fractional offsets
};

template <typename scalar_t>
__device__ inline Taps<scalar_t> taps_of(scalar_t gx, scalar_t gy, bool valid, int64_t Hs,
                                         int64_t Ws) {
  Taps<scalar_t> t;
  const scalar_t ix = detail::unnormalize_coord(gx, Ws), iy = detail::unnormalize_coord(gy, Hs);
  if (Hs <= 0 || Ws <= 0 ||
      !(valid && ix > scalar_t(-1) && ix < scalar_t(Ws) && iy > scalar_t(-1) && iy < scalar_t(Hs)))
    return t;
  const scalar_t flx = ::floor(ix), fly = ::floor(iy);
  t.inside = true;
  t.x0 = static_cast<int64_t>(flx);
  t.y0 = static_cast<int64_t>(fly);
  t.e = ix - flx;
  t.s = iy - fly;
  t.interior = Hs >= 2 && Ws >= 2 && t.x0 >= 0 && t.x0 + 1 < Ws && t.y0 >= 0 && t.y0 + 1 < Hs;
  return t;
}

// A border point's four taps as the CPU's BilinearTaps holds them: indices clamped
// inside the source, weight 0 for a tap outside (so 0 * a non-finite source value is NaN
// there too, as on the CPU).
template <typename scalar_t>
struct BorderTaps {
  int64_t index[4];
  scalar_t weight[4];
};

template <typename scalar_t>
__device__ inline BorderTaps<scalar_t> border_taps(const Taps<scalar_t>& t, int64_t Hs,
                                                   int64_t Ws) {
  const bool in_x0 = t.x0 >= 0, in_x1 = t.x0 + 1 < Ws, in_y0 = t.y0 >= 0, in_y1 = t.y0 + 1 < Hs;
  const int64_t cx0 = in_x0 ? t.x0 : t.x0 + 1, cx1 = in_x1 ? t.x0 + 1 : t.x0;
  const int64_t cy0 = in_y0 ? t.y0 : t.y0 + 1, cy1 = in_y1 ? t.y0 + 1 : t.y0;
  const scalar_t w_ = scalar_t(1) - t.e, n_ = scalar_t(1) - t.s;
  return {{cy0 * Ws + cx0, cy0 * Ws + cx1, cy1 * Ws + cx0, cy1 * Ws + cx1},
          {(in_y0 && in_x0) ? w_ * n_ : scalar_t(0), (in_y0 && in_x1) ? t.e * n_ : scalar_t(0),
           (in_y1 && in_x0) ? w_ * t.s : scalar_t(0), (in_y1 && in_x1) ? t.e * t.s : scalar_t(0)}};
}

template <typename scalar_t>
__global__ void forward_kernel(const scalar_t* __restrict__ src, const scalar_t* __restrict__ grid,
                               const bool* __restrict__ valid, int64_t B, int64_t C, int64_t Hs,
                               int64_t Ws, int64_t H, int64_t W, scalar_t* __restrict__ out) {
  const int64_t plane = H * W, n = B * C * plane;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / (C * plane), c = (i / plane) % C, p = i % plane;
    const int64_t g = b * plane + p;
    const Taps<scalar_t> t = taps_of(grid[2 * g], grid[2 * g + 1], valid[g], Hs, Ws);
    const scalar_t* sp = src + (b * C + c) * Hs * Ws;
    scalar_t v = 0;
    if (t.interior) {
      const scalar_t* q = sp + t.y0 * Ws + t.x0;
      const scalar_t top = q[0] + t.e * (q[1] - q[0]);
      const scalar_t bottom = q[Ws] + t.e * (q[Ws + 1] - q[Ws]);
      v = top + t.s * (bottom - top);
    } else if (t.inside) {
      const BorderTaps<scalar_t> q = border_taps(t, Hs, Ws);
      v = q.weight[0] * sp[q.index[0]] + q.weight[1] * sp[q.index[1]] +
          q.weight[2] * sp[q.index[2]] + q.weight[3] * sp[q.index[3]];
    }
    out[i] = v;
  }
}

template <typename scalar_t>
__global__ void grad_src_kernel(const scalar_t* __restrict__ grad_out,
                                const scalar_t* __restrict__ grid, const bool* __restrict__ valid,
                                int64_t B, int64_t C, int64_t Hs, int64_t Ws, int64_t H, int64_t W,
                                scalar_t* __restrict__ grad_src) {
  const int64_t plane = H * W, n = B * C * plane;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / (C * plane), c = (i / plane) % C, p = i % plane;
    const int64_t g = b * plane + p;
    const Taps<scalar_t> t = taps_of(grid[2 * g], grid[2 * g + 1], valid[g], Hs, Ws);
    if (!t.inside) continue;
    const scalar_t go = grad_out[i];
    scalar_t* gp = grad_src + (b * C + c) * Hs * Ws;
    if (t.interior) {
      const int64_t k = t.y0 * Ws + t.x0;
      atomic_add(gp + k, (1 - t.e) * (1 - t.s) * go);
      atomic_add(gp + k + 1, t.e * (1 - t.s) * go);
      atomic_add(gp + k + Ws, (1 - t.e) * t.s * go);
      atomic_add(gp + k + Ws + 1, t.e * t.s * go);
    } else {
      const BorderTaps<scalar_t> q = border_taps(t, Hs, Ws);
      for (int j = 0; j < 4; ++j) atomic_add(gp + q.index[j], q.weight[j] * go);
    }
  }
}

template <typename scalar_t>
__global__ void grad_grid_kernel(const scalar_t* __restrict__ grad_out,
                                 const scalar_t* __restrict__ src,
                                 const scalar_t* __restrict__ grid, const bool* __restrict__ valid,
                                 int64_t B, int64_t C, int64_t Hs, int64_t Ws, int64_t H, int64_t W,
                                 scalar_t* __restrict__ grad_grid) {
  const int64_t plane = H * W, n = B * plane;
  const scalar_t sx = scalar_t(Ws - 1) / 2, sy = scalar_t(Hs - 1) / 2;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / plane, p = i % plane;
    grad_grid[2 * i] = grad_grid[2 * i + 1] = scalar_t(0);
    const Taps<scalar_t> t = taps_of(grid[2 * i], grid[2 * i + 1], valid[i], Hs, Ws);
    if (!t.inside) continue;
    const bool in_x0 = t.x0 >= 0, in_x1 = t.x0 + 1 < Ws, in_y0 = t.y0 >= 0, in_y1 = t.y0 + 1 < Hs;
    scalar_t gx = 0, gy = 0;
    for (int64_t c = 0; c < C; ++c) {
      const scalar_t* sp = src + (b * C + c) * Hs * Ws;
      const scalar_t g = grad_out[(b * C + c) * plane + p];
      const scalar_t nw = (in_y0 && in_x0) ? sp[t.y0 * Ws + t.x0] : scalar_t(0);
      const scalar_t ne = (in_y0 && in_x1) ? sp[t.y0 * Ws + t.x0 + 1] : scalar_t(0);
      const scalar_t sw = (in_y1 && in_x0) ? sp[(t.y0 + 1) * Ws + t.x0] : scalar_t(0);
      const scalar_t se = (in_y1 && in_x1) ? sp[(t.y0 + 1) * Ws + t.x0 + 1] : scalar_t(0);
      gx += g * ((ne - nw) * (1 - t.s) + (se - sw) * t.s);
      gy += g * ((sw - nw) * (1 - t.e) + (se - ne) * t.e);
    }
    grad_grid[2 * i] = gx * sx;
    grad_grid[2 * i + 1] = gy * sy;
  }
}

at::MemoryFormat format_like(const at::Tensor& t) {
  return t.suggest_memory_format() == at::MemoryFormat::ChannelsLast
             ? at::MemoryFormat::ChannelsLast
             : at::MemoryFormat::Contiguous;
}

at::Tensor warp_bilinear_cuda(const at::Tensor& src_in, const at::Tensor& grid_in,
                              const at::Tensor& valid_in) {
  detail::check_warp_bilinear_args(src_in, grid_in, valid_in);
  // InferenceMode calls skip the autograd kernel's device check (backend.h).
  detail::check_warp_bilinear_devices(src_in, grid_in, valid_in);
  const c10::cuda::CUDAGuard guard(src_in.device());
  auto src = src_in.contiguous();
  auto grid = grid_in.contiguous();
  auto valid = valid_in.contiguous();
  const int64_t B = src.size(0), C = src.size(1), Hs = src.size(2), Ws = src.size(3);
  const int64_t H = grid.size(1), W = grid.size(2);
  auto out = at::empty({B, C, H, W}, src.options());
  if (out.numel() > 0) {
    AT_DISPATCH_FLOATING_TYPES(src.scalar_type(), "warp_bilinear_cuda", [&] {
      forward_kernel<scalar_t><<<blocks_for(out.numel()), kThreads, 0, stream()>>>(
          src.data_ptr<scalar_t>(), grid.data_ptr<scalar_t>(), valid.data_ptr<bool>(), B, C, Hs, Ws,
          H, W, out.data_ptr<scalar_t>());
    });
    check_launch("mvcnet::warp_bilinear");
  }
  return out.contiguous(format_like(src_in));
}

std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward_cuda(const at::Tensor& grad_out_in,
                                                               const at::Tensor& src_in,
                                                               const at::Tensor& grid_in,
                                                               const at::Tensor& valid_in,
                                                               std::array<bool, 2> output_mask) {
  detail::check_warp_bilinear_backward_args(grad_out_in, src_in, grid_in, valid_in);
  detail::check_warp_bilinear_devices(src_in, grid_in, valid_in);
  detail::check_same_device("mvcnet::_warp_bilinear_backward", "grad_out", grad_out_in, "src",
                            src_in);
  const c10::cuda::CUDAGuard guard(src_in.device());
  auto src = src_in.contiguous();
  auto grid = grid_in.contiguous();
  auto valid = valid_in.contiguous();
  auto grad_out = grad_out_in.to(src.scalar_type()).contiguous();
  const int64_t B = src.size(0), C = src.size(1), Hs = src.size(2), Ws = src.size(3);
  const int64_t H = grid.size(1), W = grid.size(2);
  at::Tensor grad_src, grad_grid;
  AT_DISPATCH_FLOATING_TYPES(src.scalar_type(), "warp_bilinear_backward_cuda", [&] {
    if (output_mask[0]) {
      grad_src = at::zeros_like(src);
      if (grad_out.numel() > 0 && src.numel() > 0)
        grad_src_kernel<scalar_t><<<blocks_for(grad_out.numel()), kThreads, 0, stream()>>>(
            grad_out.data_ptr<scalar_t>(), grid.data_ptr<scalar_t>(), valid.data_ptr<bool>(), B, C,
            Hs, Ws, H, W, grad_src.data_ptr<scalar_t>());
      grad_src = grad_src.contiguous(format_like(src_in));
    }
    if (output_mask[1]) {
      grad_grid = at::zeros_like(grid);
      if (grad_grid.numel() > 0 && src.numel() > 0)
        grad_grid_kernel<scalar_t><<<blocks_for(B * H * W), kThreads, 0, stream()>>>(
            grad_out.data_ptr<scalar_t>(), src.data_ptr<scalar_t>(), grid.data_ptr<scalar_t>(),
            valid.data_ptr<bool>(), B, C, Hs, Ws, H, W, grad_grid.data_ptr<scalar_t>());
    }
  });
  check_launch("mvcnet::_warp_bilinear_backward");
  return {grad_src, grad_grid};
}

}  // namespace
}  // namespace mvcnet::ops::cuda

// MVCNET_OPS_COMPOSITE=1 sends CUDA tensors to the composite path as well (the
// comparisons of scripts/gpu_check.sh): the router of the CPU kernels.
TORCH_LIBRARY_IMPL(mvcnet, CUDA, m) {
  using mvcnet::ops::detail::CpuRoute;
  m.impl("warp_bilinear", &CpuRoute<&mvcnet::ops::cuda::warp_bilinear_cuda,
                                    &mvcnet::ops::composite::warp_bilinear>::call);
  m.impl("_warp_bilinear_backward",
         &CpuRoute<&mvcnet::ops::cuda::warp_bilinear_backward_cuda,
                   &mvcnet::ops::composite::warp_bilinear_backward>::call);
}
