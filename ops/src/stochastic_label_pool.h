#pragma once

#include <ATen/ATen.h>

namespace mvcnet::ops::detail {

void check_stochastic_label_pool_args(const at::Tensor& labels, int64_t factor, int64_t seed);

}  // namespace mvcnet::ops::detail
