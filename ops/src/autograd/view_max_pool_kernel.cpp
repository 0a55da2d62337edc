#include <torch/autograd.h>
#include <torch/library.h>

#include "../view_max_pool.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops::detail {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

class ViewMaxPoolFunction : public torch::autograd::Function<ViewMaxPoolFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, const at::Tensor& feats,
                               const at::Tensor& valid) {
    at::AutoDispatchBelowADInplaceOrView guard;
    auto [pooled, index] = mvcnet::ops::view_max_pool(feats, valid);
    ctx->save_for_backward({index});
    ctx->saved_data["views"] = feats.size(0);
    ctx->mark_non_differentiable({index});
    return {pooled, index};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    return {view_max_pool_backward(grad_outputs[0], saved[0], ctx->saved_data["views"].toInt()),
            at::Tensor()};
  }
};

std::tuple<at::Tensor, at::Tensor> view_max_pool_autograd(const at::Tensor& feats,
                                                          const at::Tensor& valid) {
  check_view_max_pool_args(feats, valid);
  check_view_max_pool_devices(feats, valid);
  auto out = ViewMaxPoolFunction::apply(feats, valid);
  return {out[0], out[1]};
}

// Double backward. The backward is linear in grad_pooled (each gradient goes to the
// winning view; view_index is piecewise constant in feats, so the derivative w.r.t. feats
// is 0 almost everywhere, as for ATen's max). Its adjoint gathers the winner's entry of
// the incoming [V,B,C,H,W] gradient, written in ATen operations (differentiable again:
// any order works).
class ViewMaxPoolBackwardFunction : public torch::autograd::Function<ViewMaxPoolBackwardFunction> {
 public:
  static at::Tensor forward(AutogradContext* ctx, const at::Tensor& grad_pooled,
                            const at::Tensor& view_index, int64_t num_views) {
    ctx->set_materialize_grads(false);
    ctx->save_for_backward({view_index});
    ctx->saved_data["views"] = num_views;
    at::AutoDispatchBelowADInplaceOrView guard;
    return view_max_pool_backward(grad_pooled, view_index, num_views);
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const auto& gg = grad_outputs[0];  // [V,B,C,H,W]
    if (!gg.defined() || !ctx->needs_input_grad(0))
      return {at::Tensor(), at::Tensor(), at::Tensor()};
    const auto view_index = ctx->get_saved_variables()[0];
    const int64_t V = ctx->saved_data["views"].toInt();
    const auto views = at::arange(V, view_index.options()).view({V, 1, 1, 1, 1});
    // Index -1 (no valid view) matches no view: 0. masked_fill + sum rather than gather,
    // which would need the -1 special-cased and V = 0 kept apart.
    return {gg.masked_fill(views != view_index.unsqueeze(0), 0).sum(0), at::Tensor(), at::Tensor()};
  }
};

// The backward op's Autograd kernel: differentiable w.r.t. grad_pooled when the graph is
// being recorded (create_graph=True); otherwise it only steps below autograd, as
// LibTorch's fallthrough does for CPU and CUDA tensors (meta tensors have no such
// fallthrough and would fail without it).
at::Tensor view_max_pool_backward_autograd(const at::Tensor& grad_pooled,
                                           const at::Tensor& view_index, int64_t num_views) {
  if (at::GradMode::is_enabled() && grad_pooled.requires_grad())
    return ViewMaxPoolBackwardFunction::apply(grad_pooled, view_index, num_views);
  at::AutoDispatchBelowADInplaceOrView guard;
  return view_max_pool_backward(grad_pooled, view_index, num_views);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("view_max_pool", &mvcnet::ops::detail::view_max_pool_autograd);
  m.impl("_view_max_pool_backward", &mvcnet::ops::detail::view_max_pool_backward_autograd);
}
