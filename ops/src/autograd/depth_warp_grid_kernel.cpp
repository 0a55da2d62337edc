// The grid is a function of measured depth, poses and intrinsics, which are data in
// this project: its outputs never require grad (pose refinement would add a backward
// here). The kernel exists so that bad devices are reported before backend dispatch.
#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/autograd.h>
#include <torch/library.h>

#include "../depth_warp_grid.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops::detail {
namespace {

std::tuple<at::Tensor, at::Tensor> depth_warp_grid_autograd(
    const at::Tensor& depth_key, const at::Tensor& T_src_key, const at::Tensor& K_key,
    const at::Tensor& K_src, int64_t src_height, int64_t src_width,
    const c10::optional<at::Tensor>& depth_src, double occlusion_tol) {
  check_depth_warp_grid_args(depth_key, T_src_key, K_key, K_src, src_height, src_width, depth_src,
                             occlusion_tol);
  check_depth_warp_grid_devices(depth_key, T_src_key, K_key, K_src, depth_src);
  at::AutoDispatchBelowADInplaceOrView guard;
  return mvcnet::ops::depth_warp_grid(depth_key, T_src_key, K_key, K_src, src_height, src_width,
                                      depth_src, occlusion_tol);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("depth_warp_grid", &mvcnet::ops::detail::depth_warp_grid_autograd);
}
