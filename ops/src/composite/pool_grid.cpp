// pool_grid and its backward in tensor operations: the fine grid padded to whole
// factor x factor blocks (a block never spans more rows or columns than the grid has),
// block sums divided by the number of fine cells that exist (ceil mode).
#include <torch/library.h>

#include <algorithm>

#include "../checks.h"
#include "../math/grid_math.h"
#include "../math/size_math.h"
#include "../pool_grid.h"
#include "composite.h"

namespace mvcnet::ops::composite {
namespace {

using detail::ceil_div;

// Number of fine cells of every coarse cell along one axis: [n_coarse] in dtype.
at::Tensor block_lengths(int64_t fine, int64_t factor, const at::TensorOptions& options) {
  const auto start = at::arange(ceil_div(fine, factor), options.dtype(at::kLong)) * factor;
  return ((start + factor).clamp_max(fine) - start).to(options.dtype());
}

// 1 / (cells of the block) on valid coarse cells, 0 elsewhere: [B,Hc,Wc].
at::Tensor inverse_counts(const at::Tensor& valid_coarse, int64_t H, int64_t W, int64_t f,
                          const at::TensorOptions& options) {
  const int64_t Hc = ceil_div(H, f), Wc = ceil_div(W, f);
  const auto n =
      block_lengths(H, f, options).view({1, Hc, 1}) * block_lengths(W, f, options).view({1, 1, Wc});
  return n.reciprocal().masked_fill(~valid_coarse, 0);
}

}  // namespace

std::tuple<at::Tensor, at::Tensor> pool_grid(const at::Tensor& grid, const at::Tensor& valid,
                                             int64_t f) {
  detail::check_pool_grid_args(grid, valid, f);
  detail::check_pool_grid_devices(grid, valid);
  const int64_t B = grid.size(0), H = grid.size(1), W = grid.size(2);
  const int64_t Hc = ceil_div(H, f), Wc = ceil_div(W, f);
  if (B * Hc * Wc == 0)
    return {at::empty({B, Hc, Wc, 2}, grid.options()), at::empty({B, Hc, Wc}, valid.options())};
  const int64_t fh = std::min(f, H), fw = std::min(f, W);
  const auto g = at::constant_pad_nd(grid.permute({0, 3, 1, 2}), {0, Wc * fw - W, 0, Hc * fh - H},
                                     0);  // [B,2,Hc*fh,Wc*fw]
  const auto sums = g.reshape({B, 2, Hc, fh, Wc, fw}).sum({3, 5});
  const auto n = block_lengths(H, f, grid.options()).view({1, 1, Hc, 1}) *
                 block_lengths(W, f, grid.options()).view({1, 1, 1, Wc});
  const auto v = at::constant_pad_nd(valid, {0, Wc * fw - W, 0, Hc * fh - H}, 1)
                     .reshape({B, Hc, fh, Wc, fw})
                     .all(4)
                     .all(2);
  const auto mean = (sums / n).masked_fill(~v.unsqueeze(1), detail::kInvalidGrid);
  return {mean.permute({0, 2, 3, 1}).contiguous(), v};
}

at::Tensor pool_grid_backward(const at::Tensor& grad_coarse, const at::Tensor& valid_coarse,
                              int64_t H, int64_t W, int64_t f) {
  detail::check_pool_grid_backward_args(grad_coarse, valid_coarse, H, W, f);
  detail::check_same_device("mvcnet::_pool_grid_backward", "valid_coarse", valid_coarse,
                            "grad_coarse", grad_coarse);
  const int64_t B = grad_coarse.size(0), Hc = grad_coarse.size(1), Wc = grad_coarse.size(2);
  if (B * H * W == 0) return at::empty({B, H, W, 2}, grad_coarse.options());
  const int64_t fh = std::min(f, H), fw = std::min(f, W);
  const auto scaled =
      grad_coarse * inverse_counts(valid_coarse, H, W, f, grad_coarse.options()).unsqueeze(3);
  // Every fine cell takes its coarse cell's value: repeat each row and column, crop.
  return scaled.unsqueeze(2)
      .expand({B, Hc, fh, Wc, 2})
      .reshape({B, Hc * fh, Wc, 2})
      .unsqueeze(3)
      .expand({B, Hc * fh, Wc, fw, 2})
      .reshape({B, Hc * fh, Wc * fw, 2})
      .slice(1, 0, H)
      .slice(2, 0, W)
      .contiguous();
}

}  // namespace mvcnet::ops::composite

TORCH_LIBRARY_IMPL(mvcnet, CompositeExplicitAutograd, m) {
  m.impl("pool_grid", &mvcnet::ops::composite::pool_grid);
  m.impl("_pool_grid_backward", &mvcnet::ops::composite::pool_grid_backward);
}
