// The ops' computations written with stock ATen operations only (matrix products,
// grid_sampler_2d, masked max). Independent of the kernels: the tests compare against
// these, and the benchmark times them as the "plain PyTorch" peer.
#pragma once

#include <ATen/ATen.h>

#include <limits>
#include <tuple>

namespace mvcnet::reference {

// Pixel coordinates of a keyframe pixel grid as homogeneous rows [B, H*W, 3].
inline at::Tensor pixel_rows(int64_t B, int64_t H, int64_t W, const at::TensorOptions& opt) {
  auto ys = at::arange(H, opt).view({H, 1}).expand({H, W});
  auto xs = at::arange(W, opt).view({1, W}).expand({H, W});
  auto pix = at::stack({xs, ys, at::ones({H, W}, opt)}, -1).reshape({1, H * W, 3});
  return pix.expand({B, H * W, 3});
}

inline at::Tensor normalize(const at::Tensor& pixel, int64_t size) {
  return size > 1 ? pixel * (2.0 / double(size - 1)) - 1.0 : at::zeros_like(pixel);
}

inline std::tuple<at::Tensor, at::Tensor> depth_warp_grid(
    const at::Tensor& depth_key, const at::Tensor& T_src_key, const at::Tensor& K_key,
    const at::Tensor& K_src, int64_t Hs, int64_t Ws, const at::Tensor& depth_src = {},
    double tol = 0.05) {
  const int64_t B = depth_key.size(0), H = depth_key.size(2), W = depth_key.size(3);
  const auto opt = depth_key.options();
  auto T = T_src_key.to(depth_key.scalar_type());
  auto Kk = K_key.to(depth_key.scalar_type()), Ks = K_src.to(depth_key.scalar_type());
  auto rays = at::matmul(pixel_rows(B, H, W, opt), at::inverse(Kk).transpose(1, 2));
  auto Z = depth_key.reshape({B, H * W, 1});
  auto R = T.slice(1, 0, 3).slice(2, 0, 3), t = T.slice(1, 0, 3).slice(2, 3, 4);
  auto Xs = at::matmul(Z * rays, R.transpose(1, 2)) + t.transpose(1, 2);
  auto p = at::matmul(Xs, Ks.transpose(1, 2));
  auto zs = Xs.select(2, 2);
  auto u = p.select(2, 0) / p.select(2, 2), v = p.select(2, 1) / p.select(2, 2);
  auto Zf = Z.squeeze(2);
  auto valid = at::isfinite(Zf) & (Zf > 0) & (zs > 0) & (u >= 0) & (u <= double(Ws - 1)) &
               (v >= 0) & (v <= double(Hs - 1));
  if (depth_src.defined()) {
    auto d = depth_src.reshape({B, Hs * Ws});
    auto measured_any = at::zeros_like(valid), agrees_any = at::zeros_like(valid);
    auto x0 = at::floor(u.nan_to_num(-1)), y0 = at::floor(v.nan_to_num(-1));
    for (int dy = 0; dy <= 1; ++dy)
      for (int dx = 0; dx <= 1; ++dx) {
        auto x = x0 + dx, y = y0 + dy;
        auto inside = (x >= 0) & (x <= double(Ws - 1)) & (y >= 0) & (y <= double(Hs - 1));
        auto idx = (y.clamp(0, Hs - 1) * double(Ws) + x.clamp(0, Ws - 1)).to(at::kLong);
        auto dv = at::gather(d, 1, idx);
        auto measured = inside & at::isfinite(dv) & (dv > 0);
        measured_any = measured_any | measured;
        agrees_any = agrees_any | (measured & ((zs - dv).abs() <= tol * zs));
      }
    valid = valid & (agrees_any | ~measured_any);
  }
  auto grid = at::stack({normalize(u, Ws), normalize(v, Hs)}, -1);
  grid = at::where(valid.unsqueeze(-1), grid, at::full({}, -2.0, opt));
  return {grid.reshape({B, H, W, 2}), valid.reshape({B, H, W})};
}

inline at::Tensor warp_bilinear(const at::Tensor& src, const at::Tensor& grid,
                                const at::Tensor& valid) {
  auto out = at::grid_sampler(src, grid, /*bilinear*/ 0, /*zeros*/ 0, /*align_corners*/ true);
  return out * valid.unsqueeze(1).to(src.scalar_type());
}

inline std::tuple<at::Tensor, at::Tensor> view_max_pool(const at::Tensor& feats,
                                                        const at::Tensor& valid) {
  auto mask = valid.unsqueeze(2);  // [V,B,1,H,W]
  auto masked = feats.masked_fill(~mask, -std::numeric_limits<double>::infinity());
  auto [values, index] = masked.max(0);
  auto any = mask.any(0).expand_as(values);
  return {at::where(any, values, at::zeros({}, feats.options())),
          at::where(any, index, at::full({}, -1, index.options()))};
}

}  // namespace mvcnet::reference
