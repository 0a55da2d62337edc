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

// Double backward. The backward is linear in grad_coarse (each fine cell of a valid
// coarse cell takes its gradient over the cell count; valid is data): its adjoint is the
// block mean of the incoming fine gradient on valid coarse cells, 0 on the others,
// computed with pool_grid itself on an all-valid mask (differentiable again: any order
// works). The derivative w.r.t. the grid is 0: pool_grid is linear.
class PoolGridBackwardFunction : public torch::autograd::Function<PoolGridBackwardFunction> {
 public:
  static at::Tensor forward(AutogradContext* ctx, const at::Tensor& grad_coarse,
                            const at::Tensor& valid_coarse, int64_t fine_height, int64_t fine_width,
                            int64_t factor) {
    ctx->set_materialize_grads(false);
    ctx->save_for_backward({valid_coarse});
    ctx->saved_data["factor"] = factor;
    at::AutoDispatchBelowADInplaceOrView guard;
    return pool_grid_backward(grad_coarse, valid_coarse, fine_height, fine_width, factor);
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const auto& gg = grad_outputs[0];  // [B,H,W,2]
    variable_list grads(5);
    if (!gg.defined() || !ctx->needs_input_grad(0)) return grads;
    const auto valid_coarse = ctx->get_saved_variables()[0];
    const auto all_valid = at::ones(gg.sizes().slice(0, 3), valid_coarse.options());
    const auto mean =
        std::get<0>(mvcnet::ops::pool_grid(gg, all_valid, ctx->saved_data["factor"].toInt()));
    grads[0] = mean.masked_fill(~valid_coarse.unsqueeze(3), 0);
    return grads;
  }
};

// The backward op's Autograd kernel: differentiable w.r.t. grad_coarse when the graph is
// being recorded (create_graph=True); otherwise it only steps below autograd, as
// LibTorch's fallthrough does for CPU and CUDA tensors (meta tensors have no such
// fallthrough and would fail without it).
at::Tensor pool_grid_backward_autograd(const at::Tensor& grad_coarse,
                                       const at::Tensor& valid_coarse, int64_t fine_height,
                                       int64_t fine_width, int64_t factor) {
  if (at::GradMode::is_enabled() && grad_coarse.requires_grad())
    return PoolGridBackwardFunction::apply(grad_coarse, valid_coarse, fine_height, fine_width,
                                           factor);
  at::AutoDispatchBelowADInplaceOrView guard;
  return pool_grid_backward(grad_coarse, valid_coarse, fine_height, fine_width, factor);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("pool_grid", &mvcnet::ops::detail::pool_grid_autograd);
  m.impl("_pool_grid_backward", &mvcnet::ops::detail::pool_grid_backward_autograd);
}
