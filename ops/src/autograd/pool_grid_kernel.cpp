#include <torch/autograd.h>
#include <torch/library.h>

#include "../pool_grid.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops::detail {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

class PoolGridFunction : public torch::autograd::Function<PoolGridFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, const at::Tensor& grid,
                               const at::Tensor& valid, int64_t factor) {
    at::AutoDispatchBelowADInplaceOrView guard;
    auto [coarse, coarse_valid] = mvcnet::ops::pool_grid(grid, valid, factor);
    ctx->save_for_backward({coarse_valid});
    ctx->saved_data["height"] = grid.size(1);
    ctx->saved_data["width"] = grid.size(2);
    ctx->saved_data["factor"] = factor;
    ctx->mark_non_differentiable({coarse_valid});
    return {coarse, coarse_valid};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    auto grad =
        pool_grid_backward(grad_outputs[0], saved[0], ctx->saved_data["height"].toInt(),
                           ctx->saved_data["width"].toInt(), ctx->saved_data["factor"].toInt());
    return {grad, at::Tensor(), at::Tensor()};
  }
};

std::tuple<at::Tensor, at::Tensor> pool_grid_autograd(const at::Tensor& grid,
                                                      const at::Tensor& valid, int64_t factor) {
  check_pool_grid_args(grid, valid, factor);
  check_pool_grid_devices(grid, valid);
  auto out = PoolGridFunction::apply(grid, valid, factor);
  return {out[0], out[1]};
}

// The backward op is not differentiable itself (no double backward). Its Autograd
// kernel only steps below autograd, as LibTorch's fallthrough does for CPU and CUDA
// tensors; meta tensors have no such fallthrough and would fail without it.
at::Tensor pool_grid_backward_autograd(const at::Tensor& grad_coarse,
                                       const at::Tensor& valid_coarse, int64_t fine_height,
                                       int64_t fine_width, int64_t factor) {
  at::AutoDispatchBelowADInplaceOrView guard;
  return pool_grid_backward(grad_coarse, valid_coarse, fine_height, fine_width, factor);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("pool_grid", &mvcnet::ops::detail::pool_grid_autograd);
  m.impl("_pool_grid_backward", &mvcnet::ops::detail::pool_grid_backward_autograd);
}
