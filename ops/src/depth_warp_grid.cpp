#include "depth_warp_grid.h"

#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/library.h>

#include <array>
#include <cmath>

#include "backend.h"
#include "checks.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops {
namespace detail {

void check_depth_warp_grid_args(const at::Tensor& depth_key, const at::Tensor& T_src_key,
                                const at::Tensor& K_key, const at::Tensor& K_src,
                                int64_t src_height, int64_t src_width,
                                const c10::optional<at::Tensor>& depth_src, double occlusion_tol) {
  constexpr const char* op = "mvcnet::depth_warp_grid";
  check_dim(op, "depth_key", depth_key, 4, "[B,1,H,W]");
  check_size(op, "depth_key", depth_key, 1, 1, "[B,1,H,W]", "one depth channel");
  check_floating(op, "depth_key", depth_key);
  const int64_t B = depth_key.size(0);
  check_dim(op, "T_src_key", T_src_key, 3, "[B,4,4]");
  check_size(op, "T_src_key", T_src_key, 0, B, "[B,4,4]", "batch size of depth_key");
  check_size(op, "T_src_key", T_src_key, 1, 4, "[B,4,4]", "4x4 rigid transform");
  check_size(op, "T_src_key", T_src_key, 2, 4, "[B,4,4]", "4x4 rigid transform");
  check_floating(op, "T_src_key", T_src_key);
  for (auto [name, K] : {std::pair<const char*, const at::Tensor*>{"K_key", &K_key},
                         std::pair<const char*, const at::Tensor*>{"K_src", &K_src}}) {
    check_dim(op, name, *K, 3, "[B,3,3]");
    check_size(op, name, *K, 0, B, "[B,3,3]", "batch size of depth_key");
    check_size(op, name, *K, 1, 3, "[B,3,3]", "3x3 intrinsics");
    check_size(op, name, *K, 2, 3, "[B,3,3]", "3x3 intrinsics");
    check_floating(op, name, *K);
  }
  check_positive(op, "src_height", src_height);
  check_positive(op, "src_width", src_width);
  TORCH_CHECK(std::isfinite(occlusion_tol) && occlusion_tol >= 0, op,
              ": argument 'occlusion_tol' must be a finite value >= 0, got ", occlusion_tol);
  if (depth_src.has_value() && depth_src->defined()) {
    const at::Tensor& d = *depth_src;
    check_dim(op, "depth_src", d, 4, "[B,1,src_height,src_width]");
    check_size(op, "depth_src", d, 0, B, "[B,1,src_height,src_width]", "batch size of depth_key");
    check_size(op, "depth_src", d, 1, 1, "[B,1,src_height,src_width]", "one depth channel");
    check_size(op, "depth_src", d, 2, src_height, "[B,1,src_height,src_width]", "src_height");
    check_size(op, "depth_src", d, 3, src_width, "[B,1,src_height,src_width]", "src_width");
    check_floating(op, "depth_src", d);
  }
}

void check_depth_warp_grid_devices(const at::Tensor& depth_key, const at::Tensor& T_src_key,
                                   const at::Tensor& K_key, const at::Tensor& K_src,
                                   const c10::optional<at::Tensor>& depth_src) {
  constexpr const char* op = "mvcnet::depth_warp_grid";
  check_same_device(op, "T_src_key", T_src_key, "depth_key", depth_key);
  check_same_device(op, "K_key", K_key, "depth_key", depth_key);
  check_same_device(op, "K_src", K_src, "depth_key", depth_key);
  if (depth_src.has_value() && depth_src->defined())
    check_same_device(op, "depth_src", *depth_src, "depth_key", depth_key);
  check_backend(op, "depth_key", depth_key);
}

namespace {

constexpr const char* kDepthWarpGridOp = "mvcnet::depth_warp_grid";

using Mat3 = std::array<double, 9>;

bool all_finite(const double* m, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(m[i])) return false;
  return true;
}

// Checks K ([3,3] row-major at p) and returns its closed-form inverse.
Mat3 inverse_intrinsics(const double* K, int64_t b, const char* name) {
  TORCH_CHECK(all_finite(K, 9), kDepthWarpGridOp, ": argument '", name,
              "' has non-finite entries at batch ", b);
  TORCH_CHECK(K[6] == 0 && K[7] == 0 && K[8] == 1, kDepthWarpGridOp, ": argument '", name,
              "' at batch ", b, " must have last row [0, 0, 1], got [", K[6], ", ", K[7], ", ",
              K[8], "]");
  const double det = K[0] * K[4] - K[1] * K[3];
  TORCH_CHECK(det != 0 && std::isfinite(1 / det), kDepthWarpGridOp, ": argument '", name,
              "' at batch ", b, " is singular");
  // Inverse of [[a b c] [d e f] [0 0 1]].
  Mat3 inv{};
  inv[0] = K[4] / det;
  inv[1] = -K[1] / det;
  inv[3] = -K[3] / det;
  inv[4] = K[0] / det;
  inv[2] = -(inv[0] * K[2] + inv[1] * K[5]);
  inv[5] = -(inv[3] * K[2] + inv[4] * K[5]);
  inv[8] = 1;
  return inv;
}

Projection projection(const double* T, const double* K_key, const double* K_src, int64_t b) {
  TORCH_CHECK(all_finite(T, 16), kDepthWarpGridOp,
              ": argument 'T_src_key' has non-finite entries at batch ", b);
  TORCH_CHECK(T[12] == 0 && T[13] == 0 && T[14] == 0 && T[15] == 1, kDepthWarpGridOp,
              ": argument 'T_src_key' at batch ", b, " must have last row [0, 0, 0, 1], got [",
              T[12], ", ", T[13], ", ", T[14], ", ", T[15], "]");
  const Mat3 Kinv = inverse_intrinsics(K_key, b, "K_key");
  inverse_intrinsics(K_src, b, "K_src");  // validates K_src the same way
  Projection p;
  for (int i = 0; i < 9; ++i) p.K[i] = K_src[i];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += T[r * 4 + k] * Kinv[k * 3 + c];
      p.A[r * 3 + c] = s;
    }
    p.t[r] = T[r * 4 + 3];
  }
  return p;
}

at::Tensor host_double(const at::Tensor& t) {
  return t.to(at::TensorOptions().device(at::kCPU).dtype(at::kDouble)).contiguous();
}

}  // namespace

std::vector<Projection> projections(const at::Tensor& T_src_key, const at::Tensor& K_key,
                                    const at::Tensor& K_src) {
  const auto T = host_double(T_src_key), Kk = host_double(K_key), Ks = host_double(K_src);
  std::vector<Projection> out;
  out.reserve(T.size(0));
  for (int64_t b = 0; b < T.size(0); ++b)
    out.push_back(projection(T.data_ptr<double>() + 16 * b, Kk.data_ptr<double>() + 9 * b,
                             Ks.data_ptr<double>() + 9 * b, b));
  return out;
}

}  // namespace detail

std::tuple<at::Tensor, at::Tensor> depth_warp_grid(const at::Tensor& depth_key,
                                                   const at::Tensor& T_src_key,
                                                   const at::Tensor& K_key, const at::Tensor& K_src,
                                                   int64_t src_height, int64_t src_width,
                                                   const c10::optional<at::Tensor>& depth_src,
                                                   double occlusion_tol) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::depth_warp_grid", "")
                       .typed<decltype(depth_warp_grid)>();
  return op.call(depth_key, T_src_key, K_key, K_src, src_height, src_width, depth_src,
                 occlusion_tol);
}

}  // namespace mvcnet::ops

TORCH_LIBRARY_FRAGMENT(mvcnet, m) {
  m.def(
      "depth_warp_grid(Tensor depth_key, Tensor T_src_key, Tensor K_key, Tensor K_src, "
      "int src_height, int src_width, Tensor? depth_src=None, float occlusion_tol=0.05) "
      "-> (Tensor grid, Tensor valid)");
}
