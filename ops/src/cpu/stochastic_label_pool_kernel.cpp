#include <ATen/Parallel.h>
#include <torch/library.h>

#include "../composite/composite.h"
#include "../math/block_pooling.h"
#include "../math/counter_hash.h"
#include "../math/size_math.h"
#include "../stochastic_label_pool.h"
#include "route.h"

namespace mvcnet::ops::detail {
namespace {

at::Tensor stochastic_label_pool_cpu(const at::Tensor& labels_in, int64_t f, int64_t void_label,
                                     int64_t seed) {
  check_stochastic_label_pool_args(labels_in, f, seed);
  auto labels = labels_in.contiguous();
  const int64_t B = labels.size(0), H = labels.size(1), W = labels.size(2);
  const int64_t Hc = ceil_div(H, f), Wc = ceil_div(W, f);
  auto out = at::empty({B, Hc, Wc}, labels.options());
  if (out.numel() == 0) return out;
  // Block i draws splitmix64(key ^ i): the same for any thread count.
  const uint64_t key = label_pool_key(seed);
  const int64_t* in = labels.data_ptr<int64_t>();
  int64_t* o = out.data_ptr<int64_t>();
  at::parallel_for(0, B * Hc * Wc, 256, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const int64_t b = i / (Hc * Wc), yc = (i / Wc) % Hc, xc = i % Wc;
      o[i] = label_pool_cell(in + b * H * W, H, W, f, yc, xc, void_label, key, i);
    }
  });
  return out;
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, CPU, m) {
  using namespace mvcnet::ops::detail;  // the kernels above
  m.impl(
      "stochastic_label_pool",
      &CpuRoute<&stochastic_label_pool_cpu, &mvcnet::ops::composite::stochastic_label_pool>::call);
}
