// depth_warp_grid in tensor operations: the per-pixel formulas of math/depth_projection.h
// and the CPU kernel, term by term in the same order and in float64, so that both give
// the same grid up to the final rounding to the input's dtype. Written with the ATen
// operations that have meta kernels in LibTorch 1.13 (masked_fill, not where; x != x,
// not isnan; comparisons, not abs), so that shapes can be checked on the meta device.
#include <torch/library.h>

#include <limits>

#include "../depth_warp_grid.h"
#include "../math/depth_projection.h"
#include "../math/grid_math.h"
#include "composite.h"

namespace mvcnet::ops::composite {
namespace {

// Columns of the projection table, one row [A | t | K] per batch element.
constexpr int64_t kA = 0, kT = 9, kK = 12, kColumns = 21;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// The table on the device of depth_key. Meta tensors carry no values to check.
at::Tensor projection_table(const at::Tensor& depth_key, const at::Tensor& T_src_key,
                            const at::Tensor& K_key, const at::Tensor& K_src) {
  const auto options = depth_key.options().dtype(at::kDouble);
  const int64_t B = depth_key.size(0);
  if (depth_key.is_meta()) return at::empty({B, kColumns}, options);
  const auto proj = detail::projections(T_src_key, K_key, K_src);
  auto table = at::empty({B, kColumns}, at::TensorOptions().dtype(at::kDouble));
  double* p = table.data_ptr<double>();
  for (int64_t b = 0; b < B; ++b, p += kColumns) {
    std::copy(proj[b].A, proj[b].A + 9, p + kA);
    std::copy(proj[b].t, proj[b].t + 3, p + kT);
    std::copy(proj[b].K, proj[b].K + 9, p + kK);
  }
  return table.to(options.device());
}

// detail::occluded for every pixel: measured source depth around (us, vs), none of it
// within tol * Zs of the point's source depth Zs. All [B,H,W], float64.
at::Tensor occluded(const at::Tensor& depth_src, const at::Tensor& us, const at::Tensor& vs,
                    const at::Tensor& Zs, const at::Tensor& ok, double tol, int64_t Hs, int64_t Ws,
                    at::ScalarType depth_dtype) {
  const int64_t B = us.size(0);
  const auto d = depth_src.to(depth_dtype).to(at::kDouble).reshape({B, 1, Hs * Ws});
  const auto flat = [&](const at::Tensor& t) { return t.reshape({B, 1, -1}); };
  // Pixels that failed the projection test may hold NaN or inf: floor a safe value.
  const auto x0 = us.masked_fill(~ok, 0.0).floor().to(at::kLong);
  const auto y0 = vs.masked_fill(~ok, 0.0).floor().to(at::kLong);
  auto measured_any = at::zeros_like(ok), agrees_any = at::zeros_like(ok);
  for (int64_t dy = 0; dy <= 1; ++dy)
    for (int64_t dx = 0; dx <= 1; ++dx) {
      const auto x = x0 + dx, y = y0 + dy;
      const auto inside = (x >= 0) & (x < Ws) & (y >= 0) & (y < Hs);
      const auto index = (y * Ws + x).masked_fill(~inside, 0);
      const auto depth = at::gather(d, 2, flat(index)).view_as(us);
      // depth_measured: finite and positive; |Zs - depth| <= tol * Zs as two comparisons.
      const auto measured = inside & (depth > 0) & (depth < kInfinity);
      const auto within = Zs * tol;
      measured_any = measured_any | measured;
      agrees_any = agrees_any | (measured & (Zs - depth <= within) & (depth - Zs <= within));
    }
  return measured_any & ~agrees_any;
}

}  // namespace

std::tuple<at::Tensor, at::Tensor> depth_warp_grid(const at::Tensor& depth_key,
                                                   const at::Tensor& T_src_key,
                                                   const at::Tensor& K_key, const at::Tensor& K_src,
                                                   int64_t src_height, int64_t src_width,
                                                   const c10::optional<at::Tensor>& depth_src,
                                                   double occlusion_tol) {
  detail::check_depth_warp_grid_args(depth_key, T_src_key, K_key, K_src, src_height, src_width,
                                     depth_src, occlusion_tol);
  detail::check_depth_warp_grid_devices(depth_key, T_src_key, K_key, K_src, depth_src);
  const int64_t B = depth_key.size(0), H = depth_key.size(2), W = depth_key.size(3);
  const int64_t Hs = src_height, Ws = src_width;
  if (B == 0 || H == 0 || W == 0)  // as the CPU kernel: nothing to project, nothing checked
    return {at::empty({B, H, W, 2}, depth_key.options()),
            at::empty({B, H, W}, depth_key.options().dtype(at::kBool))};

  const auto P = projection_table(depth_key, T_src_key, K_key, K_src);
  const auto col = [&](int64_t i) { return P.select(1, i).view({B, 1, 1}); };
  const auto f64 = depth_key.options().dtype(at::kDouble);
  const auto u = at::arange(W, f64).view({1, 1, W});
  const auto v = at::arange(H, f64).view({1, H, 1});
  const auto Z = depth_key.to(at::kDouble).reshape({B, H, W});

  // row_ray and project_to_source.
  const auto rx = col(kA + 1) * v + col(kA + 2);
  const auto ry = col(kA + 4) * v + col(kA + 5);
  const auto rz = col(kA + 7) * v + col(kA + 8);
  const auto X = Z * (col(kA + 0) * u + rx) + col(kT + 0);
  const auto Y = Z * (col(kA + 3) * u + ry) + col(kT + 1);
  const auto Zs = Z * (col(kA + 6) * u + rz) + col(kT + 2);
  const auto inv = Zs.reciprocal();
  const auto us = (col(kK + 0) * X + col(kK + 1) * Y) * inv + col(kK + 2);
  const auto vs = (col(kK + 3) * X + col(kK + 4) * Y) * inv + col(kK + 5);

  const double umax = double(Ws - 1), vmax = double(Hs - 1);
  const double eps = detail::kInsideTolerance;
  // Comparisons are false for NaN, so missing (0 or NaN) and infinite depth fail here.
  auto ok = (Z > 0) & (Z < kInfinity) & (Zs > 0) & (us >= -eps) & (us <= umax + eps) &
            (vs >= -eps) & (vs <= vmax + eps);
  if (depth_src.has_value() && depth_src->defined())
    ok = ok & ~occluded(*depth_src, us, vs, Zs, ok, occlusion_tol, Hs, Ws, depth_key.scalar_type());

  const double sx = Ws > 1 ? 2.0 / umax : 0.0, ox = Ws > 1 ? -1.0 : 0.0;
  const double sy = Hs > 1 ? 2.0 / vmax : 0.0, oy = Hs > 1 ? -1.0 : 0.0;
  const auto gx = (us.clamp(0.0, umax) * sx + ox).masked_fill(~ok, detail::kInvalidGrid);
  const auto gy = (vs.clamp(0.0, vmax) * sy + oy).masked_fill(~ok, detail::kInvalidGrid);
  return {at::stack({gx, gy}, -1).to(depth_key.scalar_type()), ok};
}

}  // namespace mvcnet::ops::composite

TORCH_LIBRARY_IMPL(mvcnet, CompositeExplicitAutograd, m) {
  m.impl("depth_warp_grid", &mvcnet::ops::composite::depth_warp_grid);
}
