#include "depth_warp_grid.h"

#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/library.h>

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
