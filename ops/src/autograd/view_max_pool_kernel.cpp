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

// The backward op is not differentiable itself (no double backward). Its Autograd
// kernel only steps below autograd, as LibTorch's fallthrough does for CPU and CUDA
// tensors; meta tensors have no such fallthrough and would fail without it.
at::Tensor view_max_pool_backward_autograd(const at::Tensor& grad_pooled,
                                           const at::Tensor& view_index, int64_t num_views) {
  at::AutoDispatchBelowADInplaceOrView guard;
  return view_max_pool_backward(grad_pooled, view_index, num_views);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("view_max_pool", &mvcnet::ops::detail::view_max_pool_autograd);
  m.impl("_view_max_pool_backward", &mvcnet::ops::detail::view_max_pool_backward_autograd);
}
