// stochastic_label_pool in tensor operations: block b draws
// uniform_below(splitmix64(key ^ b), non-void pixels of b) and takes that non-void pixel,
// counted in row-major order inside the block, as the CPU kernel does. ATen has no
// unsigned 64-bit type: the hash runs on int64, whose products and sums wrap modulo
// 2^64 like uint64's; right shifts are made logical by masking the sign extension.
#include <torch/library.h>

#include <algorithm>

#include "../math/size_math.h"
#include "../stochastic_label_pool.h"
#include "composite.h"

namespace mvcnet::ops::composite {
namespace {

// The bit pattern of an unsigned 64-bit constant as int64.
constexpr int64_t bits(uint64_t u) { return static_cast<int64_t>(u); }

// Constants of detail::splitmix64 (math/counter_hash.h).
constexpr int64_t kGolden = bits(0x9e3779b97f4a7c15ULL);
constexpr int64_t kMix1 = bits(0xbf58476d1ce4e5b9ULL);
constexpr int64_t kMix2 = bits(0x94d049bb133111ebULL);

// The largest block (pixels) for which uniform_below's 32 x 32-bit products below
// cannot overflow int64.
constexpr int64_t kMaxBlockPixels = int64_t(1) << 31;

at::Tensor shift_right_logical(const at::Tensor& z, int64_t s) {
  return at::bitwise_and(at::bitwise_right_shift(z, s), bits((~uint64_t(0)) >> s));
}

at::Tensor splitmix64(at::Tensor z) {
  z = z + kGolden;
  z = at::bitwise_xor(z, shift_right_logical(z, 30)) * kMix1;
  z = at::bitwise_xor(z, shift_right_logical(z, 27)) * kMix2;
  return at::bitwise_xor(z, shift_right_logical(z, 31));
}

// floor(r * n / 2^64) for 0 <= n < 2^31: with r = hi * 2^32 + lo,
// r * n / 2^64 = (hi * n + lo * n / 2^32) / 2^32, each product below 2^63.
at::Tensor uniform_below(const at::Tensor& r, const at::Tensor& n) {
  const auto hi = shift_right_logical(r, 32), lo = at::bitwise_and(r, bits(0xffffffffULL));
  return shift_right_logical(hi * n + shift_right_logical(lo * n, 32), 32);
}

}  // namespace

at::Tensor stochastic_label_pool(const at::Tensor& labels, int64_t f, int64_t void_label,
                                 int64_t seed) {
  detail::check_stochastic_label_pool_args(labels, f, seed);
  detail::check_stochastic_label_pool_devices(labels);
  const int64_t B = labels.size(0), H = labels.size(1), W = labels.size(2);
  const int64_t Hc = detail::ceil_div(H, f), Wc = detail::ceil_div(W, f);
  if (B * Hc * Wc == 0) return at::empty({B, Hc, Wc}, labels.options());
  const int64_t fh = std::min(f, H), fw = std::min(f, W);
  TORCH_CHECK(fh * fw < kMaxBlockPixels, "mvcnet::stochastic_label_pool: blocks of ", fh, "x", fw,
              " pixels (argument 'factor' = ", f, ") are too large; at most 2^31 pixels");
  const uint64_t key = detail::label_pool_key(seed);

  // [B,Hc,Wc,fh*fw], each block's pixels in row-major order, padding void.
  const auto blocks = at::constant_pad_nd(labels, {0, Wc * fw - W, 0, Hc * fh - H}, void_label)
                          .reshape({B, Hc, fh, Wc, fw})
                          .permute({0, 1, 3, 2, 4})
                          .reshape({B, Hc, Wc, fh * fw});
  const auto labelled = blocks != void_label;
  const auto n = labelled.sum(-1);  // int64 [B,Hc,Wc]
  const auto block = at::arange(B * Hc * Wc, labels.options()).view({B, Hc, Wc});
  const auto k = uniform_below(splitmix64(at::bitwise_xor(block, bits(key))), n);
  // The k-th labelled pixel (from 0): the labelled one with k + 1 labelled up to itself.
  const auto chosen = labelled & (labelled.cumsum(-1) == (k + 1).unsqueeze(-1));
  const auto position = chosen.to(at::kByte).argmax(-1, /*keepdim=*/true);
  const auto label = at::gather(blocks, 3, position).squeeze(3);
  return label.masked_fill(n == 0, void_label);
}

}  // namespace mvcnet::ops::composite

TORCH_LIBRARY_IMPL(mvcnet, CompositeExplicitAutograd, m) {
  m.impl("stochastic_label_pool", &mvcnet::ops::composite::stochastic_label_pool);
}
