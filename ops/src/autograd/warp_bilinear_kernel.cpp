#include <torch/autograd.h>
#include <torch/library.h>

#include "../warp_bilinear.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops::detail {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

class WarpBilinearFunction : public torch::autograd::Function<WarpBilinearFunction> {
 public:
  static at::Tensor forward(AutogradContext* ctx, const at::Tensor& src, const at::Tensor& grid,
                            const at::Tensor& valid) {
    ctx->save_for_backward({src, grid, valid});
    at::AutoDispatchBelowADInplaceOrView guard;
    return mvcnet::ops::warp_bilinear(src, grid, valid);
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const std::array<bool, 2> mask{ctx->needs_input_grad(0), ctx->needs_input_grad(1)};
    auto [grad_src, grad_grid] =
        warp_bilinear_backward(grad_outputs[0], saved[0], saved[1], saved[2], mask);
    return {grad_src, grad_grid, at::Tensor()};
  }
};

at::Tensor warp_bilinear_autograd(const at::Tensor& src, const at::Tensor& grid,
                                  const at::Tensor& valid) {
  check_warp_bilinear_args(src, grid, valid);
  check_warp_bilinear_devices(src, grid, valid);
  return WarpBilinearFunction::apply(src, grid, valid);
}

// Double backward, where it is simple: grad_src is linear in grad_out, and its adjoint
// is warp_bilinear itself (differentiable again: any order works). The rest, everything
// that involves the derivative of the bilinear weights w.r.t. grid (d grad_src / d grid,
// and grad_grid w.r.t. anything), is not implemented and raises when differentiated,
// rather than silently contributing nothing. The usual case is covered: grids come from
// depth_warp_grid, which is data.
constexpr const char* kNoGridDoubleBackward =
    "mvcnet::warp_bilinear: double backward (create_graph=True) is not supported through "
    "the grid: the gradient w.r.t. grid cannot be differentiated, nor can the gradient "
    "w.r.t. src be differentiated w.r.t. grid (it can w.r.t. everything else when grid "
    "does not require grad)";

class WarpBilinearBackwardFunction
    : public torch::autograd::Function<WarpBilinearBackwardFunction> {
 public:
  // Returns the gradients output_mask asks for, in order (a custom Function cannot
  // return an undefined tensor).
  static variable_list forward(AutogradContext* ctx, const at::Tensor& grad_out,
                               const at::Tensor& src, const at::Tensor& grid,
                               const at::Tensor& valid, std::array<bool, 2> output_mask) {
    ctx->set_materialize_grads(false);
    ctx->save_for_backward({grid, valid});
    ctx->saved_data["src_asked"] = output_mask[0];
    ctx->saved_data["grid_asked"] = output_mask[1];
    at::AutoDispatchBelowADInplaceOrView guard;
    auto [grad_src, grad_grid] = warp_bilinear_backward(grad_out, src, grid, valid, output_mask);
    variable_list grads;
    if (output_mask[0]) grads.push_back(grad_src);
    if (output_mask[1]) grads.push_back(grad_grid);
    return grads;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    size_t next = 0;
    const bool src_asked = ctx->saved_data["src_asked"].toBool();
    const bool grid_asked = ctx->saved_data["grid_asked"].toBool();
    const auto gg_src = src_asked ? grad_outputs[next++] : at::Tensor();    // [B,C,Hs,Ws]
    const auto gg_grid = grid_asked ? grad_outputs[next++] : at::Tensor();  // [B,H,W,2]
    variable_list grads(5);
    const bool any =
        ctx->needs_input_grad(0) || ctx->needs_input_grad(1) || ctx->needs_input_grad(2);
    TORCH_CHECK(!(gg_grid.defined() && any), kNoGridDoubleBackward);
    TORCH_CHECK(!(gg_src.defined() && ctx->needs_input_grad(2)), kNoGridDoubleBackward);
    if (gg_src.defined() && ctx->needs_input_grad(0)) {
      const auto saved = ctx->get_saved_variables();
      grads[0] = mvcnet::ops::warp_bilinear(gg_src, saved[0], saved[1]);
    }
    return grads;  // d grad_src / d src = 0: grad_src does not depend on src
  }
};

// The backward op's Autograd kernel: recorded for a double backward when the graph is
// being built (create_graph=True) and an input requires grad; otherwise it only steps
// below autograd, as LibTorch's fallthrough does for CPU and CUDA tensors (meta tensors
// have no such fallthrough and would fail without it).
std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward_autograd(
    const at::Tensor& grad_out, const at::Tensor& src, const at::Tensor& grid,
    const at::Tensor& valid, std::array<bool, 2> output_mask) {
  if (at::GradMode::is_enabled() && (output_mask[0] || output_mask[1]) &&
      (grad_out.requires_grad() || src.requires_grad() || grid.requires_grad())) {
    auto grads = WarpBilinearBackwardFunction::apply(grad_out, src, grid, valid, output_mask);
    size_t next = 0;
    auto grad_src = output_mask[0] ? grads[next++] : at::Tensor();
    auto grad_grid = output_mask[1] ? grads[next++] : at::Tensor();
    return {grad_src, grad_grid};
  }
  at::AutoDispatchBelowADInplaceOrView guard;
  return warp_bilinear_backward(grad_out, src, grid, valid, output_mask);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("warp_bilinear", &mvcnet::ops::detail::warp_bilinear_autograd);
  m.impl("_warp_bilinear_backward", &mvcnet::ops::detail::warp_bilinear_backward_autograd);
}
