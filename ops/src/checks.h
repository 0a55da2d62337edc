// Argument validation shared by the dispatcher entries and the backend kernels.
// Every message names the op and the argument, and says what was expected.
#pragma once

#include <ATen/ATen.h>

#include <sstream>
#include <string>
#include <vector>

namespace mvcnet::ops::detail {

inline std::string shape_str(at::IntArrayRef sizes) {
  std::ostringstream s;
  s << '[';
  for (size_t i = 0; i < sizes.size(); ++i) s << (i ? "," : "") << sizes[i];
  s << ']';
  return s.str();
}

inline void check_defined(const char* op, const char* name, const at::Tensor& t) {
  TORCH_CHECK(t.defined(), op, ": argument '", name, "' is an undefined tensor");
}

inline void check_dim(const char* op, const char* name, const at::Tensor& t, int64_t dim,
                      const char* layout) {
  check_defined(op, name, t);
  TORCH_CHECK(t.dim() == dim, op, ": argument '", name, "' must be a ", dim, "-D tensor ", layout,
              ", got shape ", shape_str(t.sizes()));
}

inline void check_size(const char* op, const char* name, const at::Tensor& t, int64_t dim,
                       int64_t expected, const char* layout, const char* why) {
  TORCH_CHECK(t.size(dim) == expected, op, ": argument '", name, "' must have size ", expected,
              " in dimension ", dim, " of ", layout, " (", why, "), got shape ",
              shape_str(t.sizes()));
}

inline void check_floating(const char* op, const char* name, const at::Tensor& t) {
  TORCH_CHECK(t.scalar_type() == at::kFloat || t.scalar_type() == at::kDouble, op, ": argument '",
              name, "' must have dtype float32 or float64, got ", t.scalar_type());
}

inline void check_dtype(const char* op, const char* name, const at::Tensor& t,
                        at::ScalarType expected, const char* why) {
  TORCH_CHECK(t.scalar_type() == expected, op, ": argument '", name, "' must have dtype ", expected,
              " (", why, "), got ", t.scalar_type());
}

inline void check_same_device(const char* op, const char* name, const at::Tensor& t,
                              const char* ref_name, const at::Tensor& ref) {
  TORCH_CHECK(t.device() == ref.device(), op, ": argument '", name,
              "' must be on the same device as '", ref_name, "' (", ref.device(), "), got ",
              t.device());
}

inline void check_positive(const char* op, const char* name, int64_t v) {
  TORCH_CHECK(v > 0, op, ": argument '", name, "' must be positive, got ", v);
}

}  // namespace mvcnet::ops::detail
