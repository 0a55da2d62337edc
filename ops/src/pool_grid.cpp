#include "pool_grid.h"

#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/library.h>

#include "backend.h"
#include "checks.h"
#include "math/size_math.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops {
namespace detail {

void check_pool_grid_args(const at::Tensor& grid, const at::Tensor& valid, int64_t factor) {
  constexpr const char* op = "mvcnet::pool_grid";
  check_dim(op, "grid", grid, 4, "[B,H,W,2]");
  check_size(op, "grid", grid, 3, 2, "[B,H,W,2]", "x and y");
  check_floating(op, "grid", grid);
  check_dim(op, "valid", valid, 3, "[B,H,W]");
  for (int64_t d = 0; d < 3; ++d)
    check_size(op, "valid", valid, d, grid.size(d), "[B,H,W]", "the leading sizes of grid");
  check_dtype(op, "valid", valid, at::kBool, "a mask");
  check_positive(op, "factor", factor);
}

void check_pool_grid_backward_args(const at::Tensor& grad_coarse, const at::Tensor& valid_coarse,
                                   int64_t H, int64_t W, int64_t f) {
  check_pool_grid_args(grad_coarse, valid_coarse, f);
  const int64_t Hc = grad_coarse.size(1), Wc = grad_coarse.size(2);
  TORCH_CHECK(H >= 0 && W >= 0 && Hc == ceil_div(H, f) && Wc == ceil_div(W, f),
              "mvcnet::_pool_grid_backward: 'grad_coarse' has spatial size ", Hc, "x", Wc,
              ", expected ceil(", H, "/", f, ") x ceil(", W, "/", f, ")");
}

void check_pool_grid_devices(const at::Tensor& grid, const at::Tensor& valid) {
  constexpr const char* op = "mvcnet::pool_grid";
  check_same_device(op, "valid", valid, "grid", grid);
  check_backend(op, "grid", grid);
}

at::Tensor pool_grid_backward(const at::Tensor& grad_coarse, const at::Tensor& valid_coarse,
                              int64_t fine_height, int64_t fine_width, int64_t factor) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::_pool_grid_backward", "")
                       .typed<decltype(pool_grid_backward)>();
  return op.call(grad_coarse, valid_coarse, fine_height, fine_width, factor);
}

}  // namespace detail

std::tuple<at::Tensor, at::Tensor> pool_grid(const at::Tensor& grid, const at::Tensor& valid,
                                             int64_t factor) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::pool_grid", "")
                       .typed<decltype(pool_grid)>();
  return op.call(grid, valid, factor);
}

}  // namespace mvcnet::ops

TORCH_LIBRARY_FRAGMENT(mvcnet, m) {
  m.def("pool_grid(Tensor grid, Tensor valid, int factor) -> (Tensor grid, Tensor valid)");
  m.def(
      "_pool_grid_backward(Tensor grad_coarse, Tensor valid_coarse, int fine_height, "
      "int fine_width, int factor) -> Tensor");
}
