#include "view_max_pool.h"

#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/library.h>

#include "backend.h"
#include "checks.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops {
namespace detail {

void check_view_max_pool_args(const at::Tensor& feats, const at::Tensor& valid) {
  constexpr const char* op = "mvcnet::view_max_pool";
  check_dim(op, "feats", feats, 5, "[V,B,C,H,W]");
  check_floating(op, "feats", feats);
  check_dim(op, "valid", valid, 4, "[V,B,H,W]");
  check_size(op, "valid", valid, 0, feats.size(0), "[V,B,H,W]", "number of views of feats");
  check_size(op, "valid", valid, 1, feats.size(1), "[V,B,H,W]", "batch size of feats");
  check_size(op, "valid", valid, 2, feats.size(3), "[V,B,H,W]", "height of feats");
  check_size(op, "valid", valid, 3, feats.size(4), "[V,B,H,W]", "width of feats");
  check_dtype(op, "valid", valid, at::kBool, "a mask");
}

void check_view_max_pool_backward_args(const at::Tensor& grad_pooled, const at::Tensor& view_index,
                                       int64_t num_views) {
  constexpr const char* op = "mvcnet::_view_max_pool_backward";
  check_dim(op, "grad_pooled", grad_pooled, 4, "[B,C,H,W]");
  check_floating(op, "grad_pooled", grad_pooled);
  check_dim(op, "view_index", view_index, 4, "[B,C,H,W]");
  check_dtype(op, "view_index", view_index, at::kLong, "view indices");
  TORCH_CHECK(view_index.sizes() == grad_pooled.sizes(), op,
              ": 'view_index' and 'grad_pooled' must have the same shape, got ",
              shape_str(view_index.sizes()), " and ", shape_str(grad_pooled.sizes()));
  TORCH_CHECK(num_views >= 0, op, ": argument 'num_views' must be >= 0, got ", num_views);
  // The kernels index views with it (the AVX2 path in 32 bits): out of range is refused,
  // not wrapped. Checked on CPU tensors (kernels and composite path alike). Elsewhere
  // the composite path only compares indices (nothing is indexed with them), so an
  // out-of-range one gets no gradient; checking would synchronise a GPU on every
  // backward. A meta tensor has no values.
  if (view_index.numel() > 0 && view_index.device().is_cpu()) {
    // Over memory order where the tensor is dense: ATen's reduction over a channels-last
    // view is 3x slower than the whole backward kernel.
    const auto values = view_index.is_non_overlapping_and_dense()
                            ? view_index.as_strided({view_index.numel()}, {1})
                            : view_index;
    const auto [lo, hi] = at::aminmax(values);
    const int64_t min = lo.item<int64_t>(), max = hi.item<int64_t>();
    TORCH_CHECK(min >= -1 && max < num_views, op, ": argument 'view_index' must lie in [-1, ",
                num_views, "), got values from ", min, " to ", max);
  }
}

bool views_channels_last(const at::Tensor& feats) {
  const int64_t B = feats.size(1), C = feats.size(2), H = feats.size(3), W = feats.size(4);
  const auto s = feats.strides();
  return !feats.is_contiguous() && s[4] == C && s[3] == W * C && s[2] == 1 && s[1] == H * W * C &&
         (feats.size(0) == 1 || s[0] == B * H * W * C);
}

void check_view_max_pool_devices(const at::Tensor& feats, const at::Tensor& valid) {
  constexpr const char* op = "mvcnet::view_max_pool";
  check_same_device(op, "valid", valid, "feats", feats);
  check_backend(op, "feats", feats);
}

at::Tensor view_max_pool_backward(const at::Tensor& grad_pooled, const at::Tensor& view_index,
                                  int64_t num_views) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::_view_max_pool_backward", "")
                       .typed<decltype(view_max_pool_backward)>();
  return op.call(grad_pooled, view_index, num_views);
}

}  // namespace detail

std::tuple<at::Tensor, at::Tensor> view_max_pool(const at::Tensor& feats, const at::Tensor& valid) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::view_max_pool", "")
                       .typed<decltype(view_max_pool)>();
  return op.call(feats, valid);
}

}  // namespace mvcnet::ops

TORCH_LIBRARY_FRAGMENT(mvcnet, m) {
  m.def("view_max_pool(Tensor feats, Tensor valid) -> (Tensor pooled, Tensor view_index)");
  m.def("_view_max_pool_backward(Tensor grad_pooled, Tensor view_index, int num_views) -> Tensor");
}
