#pragma once

#include <ATen/ATen.h>

namespace mvcnet::ops::detail {

// Shape, dtype and scalar arguments, called by the autograd kernel and by every backend
// kernel (which InferenceMode reaches directly).
void check_stochastic_label_pool_args(const at::Tensor& labels, int64_t factor, int64_t seed);

// The key of the counter-based draw (math/counter_hash.h): splitmix64 of the seed, or of
// a value drawn from ATen's default CPU generator when seed is -1. Every backend uses
// it, so a seed gives the same labels on every device.
uint64_t label_pool_key(int64_t seed);

// Device (backend.h): labels on a device with a backend. Called by the autograd kernel
// only, after check_stochastic_label_pool_args.
void check_stochastic_label_pool_devices(const at::Tensor& labels);

}  // namespace mvcnet::ops::detail
