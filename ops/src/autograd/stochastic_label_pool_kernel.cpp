// Labels are integers: nothing to differentiate. Registered so that devices without a
// backend are reported with the argument's name.
#include <torch/library.h>

#include "../stochastic_label_pool.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::ops::detail {
namespace {

at::Tensor stochastic_label_pool_autograd(const at::Tensor& labels, int64_t factor,
                                          int64_t void_label, int64_t seed) {
  check_stochastic_label_pool_args(labels, factor, seed);
  check_stochastic_label_pool_devices(labels);
  at::AutoDispatchBelowADInplaceOrView guard;
  return mvcnet::ops::stochastic_label_pool(labels, factor, void_label, seed);
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, Autograd, m) {
  m.impl("stochastic_label_pool", &mvcnet::ops::detail::stochastic_label_pool_autograd);
}
