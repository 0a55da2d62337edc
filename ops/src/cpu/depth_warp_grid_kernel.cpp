#include <ATen/Parallel.h>
#include <torch/library.h>

#include <cmath>

#include "../composite/composite.h"
#include "../depth_warp_grid.h"
#include "../math/depth_projection.h"
#include "../math/grid_math.h"
#include "route.h"

namespace mvcnet::ops::detail {
namespace {

// Projection of one row, written branch-free so that the compiler vectorises it; the
// occlusion test (branchy, only with depth_src) runs afterwards on the valid pixels.
template <typename scalar_t>
void warp_grid_rows(const scalar_t* depth, const scalar_t* dsrc, const Projection& P, int64_t H,
                    int64_t W, int64_t Hs, int64_t Ws, double tol, int64_t row_begin,
                    int64_t row_end, scalar_t* grid, bool* valid) {
  const double umax = double(Ws - 1), vmax = double(Hs - 1);
  const double sx = Ws > 1 ? 2.0 / umax : 0.0, ox = Ws > 1 ? -1.0 : 0.0;
  const double sy = Hs > 1 ? 2.0 / vmax : 0.0, oy = Hs > 1 ? -1.0 : 0.0;
  for (int64_t v = row_begin; v < row_end; ++v) {
    const scalar_t* z_row = depth + v * W;
    scalar_t* g_row = grid + 2 * v * W;
    bool* m_row = valid + v * W;
    const RowRay ray = row_ray(P, v);
    for (int64_t u = 0; u < W; ++u) {
      const double Z = static_cast<double>(z_row[u]);
      double us, vs;
      const double Zs = project_to_source(P, ray, u, Z, us, vs);
      const bool ok = lands_in_source(Z, Zs, us, vs, umax, vmax);
      const double uc = std::min(std::max(us, 0.0), umax), vc = std::min(std::max(vs, 0.0), vmax);
      g_row[2 * u] = static_cast<scalar_t>(ok ? uc * sx + ox : kInvalidGrid);
      g_row[2 * u + 1] = static_cast<scalar_t>(ok ? vc * sy + oy : kInvalidGrid);
      m_row[u] = ok;
    }
    if (!dsrc) continue;
    for (int64_t u = 0; u < W; ++u) {
      if (!m_row[u]) continue;
      double us, vs;
      const double Zs = project_to_source(P, ray, u, static_cast<double>(z_row[u]), us, vs);
      if (occluded(dsrc, Hs, Ws, us, vs, Zs, tol)) {
        m_row[u] = false;
        g_row[2 * u] = g_row[2 * u + 1] = static_cast<scalar_t>(kInvalidGrid);
      }
    }
  }
}

std::tuple<at::Tensor, at::Tensor> depth_warp_grid_cpu(
    const at::Tensor& depth_key, const at::Tensor& T_src_key, const at::Tensor& K_key,
    const at::Tensor& K_src, int64_t src_height, int64_t src_width,
    const c10::optional<at::Tensor>& depth_src, double occlusion_tol) {
  check_depth_warp_grid_args(depth_key, T_src_key, K_key, K_src, src_height, src_width, depth_src,
                             occlusion_tol);
  const int64_t B = depth_key.size(0), H = depth_key.size(2), W = depth_key.size(3);
  auto depth = depth_key.contiguous();
  at::Tensor dsrc;
  if (depth_src.has_value() && depth_src->defined())
    dsrc = depth_src->to(depth.scalar_type()).contiguous();
  auto grid = at::empty({B, H, W, 2}, depth.options());
  auto valid = at::empty({B, H, W}, depth.options().dtype(at::kBool));
  if (B == 0 || H == 0 || W == 0) return {grid, valid};

  const std::vector<Projection> proj = projections(T_src_key, K_key, K_src);

  AT_DISPATCH_FLOATING_TYPES(depth.scalar_type(), "depth_warp_grid_cpu", [&] {
    const scalar_t* dp = depth.data_ptr<scalar_t>();
    const scalar_t* sp = dsrc.defined() ? dsrc.data_ptr<scalar_t>() : nullptr;
    scalar_t* gp = grid.data_ptr<scalar_t>();
    bool* vp = valid.data_ptr<bool>();
    const int64_t grain = std::max<int64_t>(1, 4096 / std::max<int64_t>(W, 1));
    at::parallel_for(0, B * H, grain, [&](int64_t begin, int64_t end) {
      for (int64_t r = begin; r < end;) {
        const int64_t b = r / H, row = r % H;
        const int64_t row_end = std::min(H, row + (end - r));
        warp_grid_rows(dp + b * H * W, sp ? sp + b * src_height * src_width : nullptr, proj[b], H,
                       W, src_height, src_width, occlusion_tol, row, row_end, gp + b * H * W * 2,
                       vp + b * H * W);
        r += row_end - row;
      }
    });
  });
  return {grid, valid};
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, CPU, m) {
  using namespace mvcnet::ops::detail;  // the kernels above
  m.impl("depth_warp_grid",
         &CpuRoute<&depth_warp_grid_cpu, &mvcnet::ops::composite::depth_warp_grid>::call);
}
