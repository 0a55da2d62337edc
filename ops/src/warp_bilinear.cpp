#include "warp_bilinear.h"

#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/library.h>

#include "backend.h"
#include "checks.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops {
namespace detail {

void check_warp_bilinear_args(const at::Tensor& src, const at::Tensor& grid,
                              const at::Tensor& valid) {
  constexpr const char* op = "mvcnet::warp_bilinear";
  check_dim(op, "src", src, 4, "[B,C,Hs,Ws]");
  check_floating(op, "src", src);
  check_dim(op, "grid", grid, 4, "[B,H,W,2]");
  check_size(op, "grid", grid, 0, src.size(0), "[B,H,W,2]", "batch size of src");
  check_size(op, "grid", grid, 3, 2, "[B,H,W,2]", "x and y");
  check_dtype(op, "grid", grid, src.scalar_type(), "the dtype of src");
  check_dim(op, "valid", valid, 3, "[B,H,W]");
  for (int64_t d = 0; d < 3; ++d)
    check_size(op, "valid", valid, d, grid.size(d), "[B,H,W]", "the leading sizes of grid");
  check_dtype(op, "valid", valid, at::kBool, "a mask");
}

void check_warp_bilinear_backward_args(const at::Tensor& grad_out, const at::Tensor& src,
                                       const at::Tensor& grid, const at::Tensor& valid) {
  check_warp_bilinear_args(src, grid, valid);
  const std::array<int64_t, 4> expected{src.size(0), src.size(1), grid.size(1), grid.size(2)};
  check_defined("mvcnet::_warp_bilinear_backward", "grad_out", grad_out);
  TORCH_CHECK(grad_out.sizes() == at::IntArrayRef(expected),
              "mvcnet::_warp_bilinear_backward: argument 'grad_out' must have shape [B,C,H,W] = ",
              shape_str(expected), ", got ", shape_str(grad_out.sizes()));
}

void check_warp_bilinear_devices(const at::Tensor& src, const at::Tensor& grid,
                                 const at::Tensor& valid) {
  constexpr const char* op = "mvcnet::warp_bilinear";
  check_same_device(op, "grid", grid, "src", src);
  check_same_device(op, "valid", valid, "src", src);
  check_backend(op, "src", src);
}

std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward(const at::Tensor& grad_out,
                                                          const at::Tensor& src,
                                                          const at::Tensor& grid,
                                                          const at::Tensor& valid,
                                                          std::array<bool, 2> output_mask) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::_warp_bilinear_backward", "")
                       .typed<decltype(warp_bilinear_backward)>();
  return op.call(grad_out, src, grid, valid, output_mask);
}

}  // namespace detail

at::Tensor warp_bilinear(const at::Tensor& src, const at::Tensor& grid, const at::Tensor& valid) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::warp_bilinear", "")
                       .typed<decltype(warp_bilinear)>();
  return op.call(src, grid, valid);
}

}  // namespace mvcnet::ops

TORCH_LIBRARY_FRAGMENT(mvcnet, m) {
  m.def("warp_bilinear(Tensor src, Tensor grid, Tensor valid) -> Tensor");
  m.def(
      "_warp_bilinear_backward(Tensor grad_out, Tensor src, Tensor grid, Tensor valid, "
      "bool[2] output_mask) -> (Tensor grad_src, Tensor grad_grid)");
}
