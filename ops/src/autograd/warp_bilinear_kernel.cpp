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

// The backward op is not differentiable itself (no double backward). Its Autograd
// kernel only steps below autograd, as LibTorch's fallthrough does for CPU and CUDA
// tensors; meta tensors have no such fallthrough and would fail without it.
std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward_autograd(
    const at::Tensor& grad_out, const at::Tensor& src, const at::Tensor& grid,
    const at::Tensor& valid, std::array<bool, 2> output_mask) {
  at::AutoDispatchBelowADInplaceOrView guard;
  return warp_bilinear_backward(grad_out, src, grid, valid, output_mask);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("warp_bilinear", &mvcnet::ops::detail::warp_bilinear_autograd);
  m.impl("_warp_bilinear_backward", &mvcnet::ops::detail::warp_bilinear_backward_autograd);
}
