// view_max_pool and its backward in tensor operations. The winner is decided as the CPU
// kernel decides it: the maximum over the valid views, ties to the lowest view index,
// the first NaN over any number. A masked max alone gets two cases wrong (an invalid
// view could win a tie with a valid -inf), so the winner is the first valid view that
// holds the maximum.
#include <torch/library.h>

#include <limits>

#include "../view_max_pool.h"
#include "composite.h"

namespace mvcnet::ops::composite {

std::tuple<at::Tensor, at::Tensor> view_max_pool(const at::Tensor& feats, const at::Tensor& valid) {
  detail::check_view_max_pool_args(feats, valid);
  detail::check_view_max_pool_devices(feats, valid);
  const int64_t V = feats.size(0);
  auto shape = feats.sizes().slice(1).vec();
  if (V == 0)
    return {at::zeros(shape, feats.options()),
            at::full(shape, -1, feats.options().dtype(at::kLong))};
  const auto mask = valid.unsqueeze(2).expand_as(feats);  // [V,B,C,H,W]
  const auto top =
      feats.masked_fill(~mask, -std::numeric_limits<double>::infinity()).amax(0, /*keepdim=*/true);
  // x != x: NaN (isnan has no meta kernel in LibTorch 1.13, nor has where).
  const auto holds = mask & ((feats == top) | ((feats != feats) & (top != top)));
  // argmax of a 0/1 tensor: the first 1 (ATen returns the first maximal index).
  const auto first = holds.to(at::kByte).argmax(0);
  const auto any = holds.any(0);
  return {top.squeeze(0).masked_fill(~any, 0), first.masked_fill(~any, -1)};
}

at::Tensor view_max_pool_backward(const at::Tensor& grad_pooled, const at::Tensor& view_index,
                                  int64_t num_views) {
  detail::check_view_max_pool_backward_args(grad_pooled, view_index, num_views);
  const auto views = at::arange(num_views, view_index.options()).view({num_views, 1, 1, 1, 1});
  return grad_pooled.unsqueeze(0).masked_fill(views != view_index.unsqueeze(0), 0);
}

}  // namespace mvcnet::ops::composite

TORCH_LIBRARY_IMPL(mvcnet, CompositeExplicitAutograd, m) {
  m.impl("view_max_pool", &mvcnet::ops::composite::view_max_pool);
  m.impl("_view_max_pool_backward", &mvcnet::ops::composite::view_max_pool_backward);
}
