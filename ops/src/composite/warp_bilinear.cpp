// warp_bilinear and its backward in tensor operations, with the taps of
// math/bilinear_taps.h: a point reads the source when it lies inside (-1, Ws) x (-1, Hs)
// in pixels, its top-left tap is the floor, taps outside the source read 0. Gathers and
// scatter-adds over int64 tap indices, shared by all channels; masked_fill rather than
// where, which has no meta kernel in LibTorch 1.13.
#include <torch/library.h>

#include "../checks.h"
#include "../warp_bilinear.h"
#include "composite.h"

namespace mvcnet::ops::composite {
namespace {

// The four taps (nw, ne, sw, se) of every output pixel, flattened to [B,1,H*W].
struct Taps {
  at::Tensor reads;  // bool: valid and inside (-1, Ws) x (-1, Hs); the rest is 0 there
  at::Tensor e, s;   // fractional offsets of the point from its top-left tap
  std::array<at::Tensor, 4> index;   // int64 into the Hs*Ws plane (0 where outside)
  std::array<at::Tensor, 4> inside;  // bool: the tap lies inside the source
  std::array<at::Tensor, 4> weight;  // bilinear weight, 0 where the tap is outside
};

Taps taps_of(const at::Tensor& grid, const at::Tensor& valid, int64_t Hs, int64_t Ws) {
  const int64_t B = grid.size(0);
  const auto flat = [&](const at::Tensor& t) { return t.reshape({B, 1, -1}); };
  // unnormalize_coord, in the grid's dtype as the kernels compute it.
  const auto ix = flat((grid.select(3, 0) + 1) / 2 * double(Ws - 1));
  const auto iy = flat((grid.select(3, 1) + 1) / 2 * double(Hs - 1));
  Taps t;
  // Also rejects NaN: no tap of such a point lies inside the source.
  t.reads = flat(valid) & (ix > -1) & (ix < double(Ws)) & (iy > -1) & (iy < double(Hs));
  const auto x = ix.masked_fill(~t.reads, 0), y = iy.masked_fill(~t.reads, 0);
  const auto fx = x.floor(), fy = y.floor();
  t.e = x - fx;
  t.s = y - fy;
  const auto x0 = fx.to(at::kLong), y0 = fy.to(at::kLong);
  const std::array<at::Tensor, 2> xs{x0, x0 + 1}, ys{y0, y0 + 1};
  const std::array<at::Tensor, 2> wx{1 - t.e, t.e}, wy{1 - t.s, t.s};
  for (int k = 0; k < 4; ++k) {
    const int dy = k / 2, dx = k % 2;
    t.inside[k] = t.reads & (xs[dx] >= 0) & (xs[dx] < Ws) & (ys[dy] >= 0) & (ys[dy] < Hs);
    t.index[k] = (ys[dy] * Ws + xs[dx]).masked_fill(~t.inside[k], 0);
    t.weight[k] = (wx[dx] * wy[dy]).masked_fill(~t.inside[k], 0);
  }
  return t;
}

// The source values at tap k, [B,C,H*W]; 0 where the tap is outside.
at::Tensor tap_values(const at::Tensor& src_flat, const Taps& t, int k) {
  const auto index = t.index[k].expand({src_flat.size(0), src_flat.size(1), -1});
  return at::gather(src_flat, 2, index).masked_fill(~t.inside[k], 0);
}

}  // namespace

at::Tensor warp_bilinear(const at::Tensor& src, const at::Tensor& grid, const at::Tensor& valid) {
  detail::check_warp_bilinear_args(src, grid, valid);
  detail::check_warp_bilinear_devices(src, grid, valid);
  const int64_t B = src.size(0), C = src.size(1), Hs = src.size(2), Ws = src.size(3);
  const int64_t H = grid.size(1), W = grid.size(2);
  if (B * C * H * W == 0 || Hs * Ws == 0) return at::zeros({B, C, H, W}, src.options());
  const auto t = taps_of(grid, valid, Hs, Ws);
  const auto src_flat = src.reshape({B, C, Hs * Ws});
  auto out = t.weight[0] * tap_values(src_flat, t, 0);
  for (int k = 1; k < 4; ++k) out = out + t.weight[k] * tap_values(src_flat, t, k);
  return out.view({B, C, H, W});
}

std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward(const at::Tensor& grad_out,
                                                          const at::Tensor& src,
                                                          const at::Tensor& grid,
                                                          const at::Tensor& valid,
                                                          std::array<bool, 2> output_mask) {
  detail::check_warp_bilinear_backward_args(grad_out, src, grid, valid);
  detail::check_warp_bilinear_devices(src, grid, valid);
  detail::check_same_device("mvcnet::_warp_bilinear_backward", "grad_out", grad_out, "src", src);
  const int64_t B = src.size(0), C = src.size(1), Hs = src.size(2), Ws = src.size(3);
  const int64_t H = grid.size(1), W = grid.size(2);
  at::Tensor grad_src, grad_grid;
  if (output_mask[0]) grad_src = at::zeros_like(src, at::MemoryFormat::Contiguous);
  if (output_mask[1]) grad_grid = at::zeros_like(grid, at::MemoryFormat::Contiguous);
  if (B * C * H * W == 0 || Hs * Ws == 0) return {grad_src, grad_grid};

  const auto t = taps_of(grid, valid, Hs, Ws);
  const auto g = grad_out.to(src.scalar_type()).reshape({B, C, H * W});
  if (output_mask[0]) {
    auto flat = grad_src.view({B, C, Hs * Ws});
    for (int k = 0; k < 4; ++k)
      flat.scatter_add_(2, t.index[k].expand({B, C, -1}), t.weight[k] * g);
  }
  if (output_mask[1]) {
    const auto src_flat = src.reshape({B, C, Hs * Ws});
    const auto nw = tap_values(src_flat, t, 0), ne = tap_values(src_flat, t, 1);
    const auto sw = tap_values(src_flat, t, 2), se = tap_values(src_flat, t, 3);
    // d out / d (ix, iy) summed over channels, then the chain rule of unnormalize_coord.
    const auto gx = (g * ((ne - nw) * (1 - t.s) + (se - sw) * t.s)).sum(1, /*keepdim=*/true);
    const auto gy = (g * ((sw - nw) * (1 - t.e) + (se - ne) * t.e)).sum(1, /*keepdim=*/true);
    const double sx = double(Ws - 1) / 2, sy = double(Hs - 1) / 2;
    const auto both = at::stack({gx * sx, gy * sy}, -1).masked_fill(~t.reads.unsqueeze(-1), 0);
    grad_grid.copy_(both.view({B, H, W, 2}));
  }
  return {grad_src, grad_grid};
}

}  // namespace mvcnet::ops::composite

TORCH_LIBRARY_IMPL(mvcnet, CompositeExplicitAutograd, m) {
  m.impl("warp_bilinear", &mvcnet::ops::composite::warp_bilinear);
  m.impl("_warp_bilinear_backward", &mvcnet::ops::composite::warp_bilinear_backward);
}
