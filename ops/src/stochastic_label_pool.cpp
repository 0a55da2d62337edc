#include "stochastic_label_pool.h"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/library.h>

#include <mutex>

#include "backend.h"
#include "checks.h"
#include "math/counter_hash.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops {
namespace detail {

void check_stochastic_label_pool_args(const at::Tensor& labels, int64_t factor, int64_t seed) {
  constexpr const char* op = "mvcnet::stochastic_label_pool";
  check_dim(op, "labels", labels, 3, "[B,H,W]");
  check_dtype(op, "labels", labels, at::kLong, "class labels");
  check_positive(op, "factor", factor);
  TORCH_CHECK(seed >= -1, op,
              ": argument 'seed' must be >= 0, or -1 for the default generator, got ", seed);
}

uint64_t label_pool_key(int64_t seed) {
  uint64_t s = static_cast<uint64_t>(seed);
  if (seed < 0) {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    s = at::check_generator<at::CPUGeneratorImpl>(gen)->random64();
  }
  return splitmix64(s);
}

void check_stochastic_label_pool_devices(const at::Tensor& labels) {
  check_backend("mvcnet::stochastic_label_pool", "labels", labels);
}

}  // namespace detail

at::Tensor stochastic_label_pool(const at::Tensor& labels, int64_t factor, int64_t void_label,
                                 int64_t seed) {
  static auto op = c10::Dispatcher::singleton()
                       .findSchemaOrThrow("mvcnet::stochastic_label_pool", "")
                       .typed<decltype(stochastic_label_pool)>();
  return op.call(labels, factor, void_label, seed);
}

}  // namespace mvcnet::ops

TORCH_LIBRARY_FRAGMENT(mvcnet, m) {
  m.def(
      "stochastic_label_pool(Tensor labels, int factor, int void_label=0, int seed=-1) -> "
      "Tensor");
}
