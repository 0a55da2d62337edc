// depth_warp_grid on CUDA: one thread per keyframe pixel, the per-pixel geometry of
// math/depth_projection.h (the CPU kernel's). The projections are computed and checked
// on the host (projections(): 41 numbers per batch element) and copied to the device.
#include <torch/library.h>

#include <cmath>
#include <cstring>

#include "../composite/composite.h"
#include "../cpu/route.h"
#include "../depth_warp_grid.h"
#include "../math/depth_projection.h"
#include "../math/grid_math.h"
#include "launch.cuh"

namespace mvcnet::ops::cuda {
namespace {

using detail::Projection;

template <typename scalar_t>
__global__ void depth_warp_grid_kernel(const scalar_t* __restrict__ depth,
                                       const scalar_t* __restrict__ dsrc,
                                       const Projection* __restrict__ proj, int64_t B, int64_t H,
                                       int64_t W, int64_t Hs, int64_t Ws, double tol,
                                       scalar_t* __restrict__ grid, bool* __restrict__ valid) {
  const double umax = double(Ws - 1), vmax = double(Hs - 1);
  const double sx = Ws > 1 ? 2.0 / umax : 0.0, ox = Ws > 1 ? -1.0 : 0.0;
  const double sy = Hs > 1 ? 2.0 / vmax : 0.0, oy = Hs > 1 ? -1.0 : 0.0;
  const int64_t n = B * H * W;
  for (int64_t i = blockIdx.x * int64_t(blockDim.x) + threadIdx.x; i < n;
       i += int64_t(blockDim.x) * gridDim.x) {
    const int64_t b = i / (H * W), v = (i / W) % H, u = i % W;
    const Projection& P = proj[b];
    const detail::RowRay ray = detail::row_ray(P, double(v));
    const double Z = static_cast<double>(depth[i]);
    double us, vs;
    const double Zs = detail::project_to_source(P, ray, double(u), Z, us, vs);
    bool ok = detail::lands_in_source(Z, Zs, us, vs, umax, vmax);
    if (ok && dsrc && detail::occluded(dsrc + b * Hs * Ws, Hs, Ws, us, vs, Zs, tol)) ok = false;
    const double uc = fmin(fmax(us, 0.0), umax), vc = fmin(fmax(vs, 0.0), vmax);
    grid[2 * i] = static_cast<scalar_t>(ok ? uc * sx + ox : detail::kInvalidGrid);
    grid[2 * i + 1] = static_cast<scalar_t>(ok ? vc * sy + oy : detail::kInvalidGrid);
    valid[i] = ok;
  }
}

std::tuple<at::Tensor, at::Tensor> depth_warp_grid_cuda(
    const at::Tensor& depth_key, const at::Tensor& T_src_key, const at::Tensor& K_key,
    const at::Tensor& K_src, int64_t src_height, int64_t src_width,
    const c10::optional<at::Tensor>& depth_src, double occlusion_tol) {
  detail::check_depth_warp_grid_args(depth_key, T_src_key, K_key, K_src, src_height, src_width,
                                     depth_src, occlusion_tol);
  detail::check_depth_warp_grid_devices(depth_key, T_src_key, K_key, K_src, depth_src);
  const c10::cuda::CUDAGuard guard(depth_key.device());
  const int64_t B = depth_key.size(0), H = depth_key.size(2), W = depth_key.size(3);
  auto depth = depth_key.contiguous();
  at::Tensor dsrc;
  if (depth_src.has_value() && depth_src->defined())
    dsrc = depth_src->to(depth.scalar_type()).contiguous();
  auto grid = at::empty({B, H, W, 2}, depth.options());
  auto valid = at::empty({B, H, W}, depth.options().dtype(at::kBool));
  if (B == 0 || H == 0 || W == 0) return {grid, valid};
  const std::vector<Projection> proj = detail::projections(T_src_key, K_key, K_src);
  // A blocking copy in the stream's order: the host vector may go once it returns.
  auto host = at::empty({int64_t(proj.size() * sizeof(Projection))}, at::kByte);
  std::memcpy(host.data_ptr(), proj.data(), proj.size() * sizeof(Projection));
  const auto proj_bytes = host.to(depth.device());
  AT_DISPATCH_FLOATING_TYPES(depth.scalar_type(), "depth_warp_grid_cuda", [&] {
    depth_warp_grid_kernel<scalar_t><<<blocks_for(B * H * W), kThreads, 0, stream()>>>(
        depth.data_ptr<scalar_t>(), dsrc.defined() ? dsrc.data_ptr<scalar_t>() : nullptr,
        reinterpret_cast<const Projection*>(proj_bytes.data_ptr()), B, H, W, src_height, src_width,
        occlusion_tol, grid.data_ptr<scalar_t>(), valid.data_ptr<bool>());
  });
  check_launch("mvcnet::depth_warp_grid");
  return {grid, valid};
}

}  // namespace
}  // namespace mvcnet::ops::cuda

// MVCNET_OPS_COMPOSITE=1 sends CUDA tensors to the composite path as well (the
// comparisons of scripts/gpu_check.sh): the router of the CPU kernels.
TORCH_LIBRARY_IMPL(mvcnet, CUDA, m) {
  using mvcnet::ops::detail::CpuRoute;
  m.impl("depth_warp_grid", &CpuRoute<&mvcnet::ops::cuda::depth_warp_grid_cuda,
                                      &mvcnet::ops::composite::depth_warp_grid>::call);
}
