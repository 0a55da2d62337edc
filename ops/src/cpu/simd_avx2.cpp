#include "simd_avx2.h"

#include <immintrin.h>

#include <algorithm>

#define MVCNET_AVX2 __attribute__((target("avx2,fma")))

namespace mvcnet::ops::detail::avx2 {

MVCNET_AVX2 int64_t view_max(const float* feats, int64_t view_stride, const bool* valid,
                             int64_t mask_stride, int64_t views, int64_t n, float* pooled,
                             int64_t* index) {
  int64_t k = 0;
  const auto zero = _mm256_setzero_si256();
  for (; k + 8 <= n; k += 8) {
    auto best = _mm256_setzero_ps();
    auto arg = _mm256_set1_epi32(-1);
    for (int64_t v = 0; v < views; ++v) {
      const auto x = _mm256_loadu_ps(feats + v * view_stride + k);
      const auto bytes =
          _mm_loadl_epi64(reinterpret_cast<const __m128i*>(valid + v * mask_stride + k));
      const auto m = _mm256_cmpgt_epi32(_mm256_cvtepu8_epi32(bytes), zero);
      const auto first = _mm256_cmpgt_epi32(zero, arg);  // no valid view yet
      const auto larger = _mm256_castps_si256(_mm256_cmp_ps(x, best, _CMP_GT_OQ));
      // The first NaN: x is NaN and best is not.
      const auto nan = _mm256_castps_si256(_mm256_andnot_ps(_mm256_cmp_ps(best, best, _CMP_UNORD_Q),
                                                            _mm256_cmp_ps(x, x, _CMP_UNORD_Q)));
      const auto take = _mm256_and_si256(m, _mm256_or_si256(first, _mm256_or_si256(larger, nan)));
      best = _mm256_blendv_ps(best, x, _mm256_castsi256_ps(take));
      arg = _mm256_blendv_epi8(arg, _mm256_set1_epi32(static_cast<int>(v)), take);
    }
    _mm256_storeu_ps(pooled + k, best);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(index + k),
                        _mm256_cvtepi32_epi64(_mm256_castsi256_si128(arg)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(index + k + 4),
                        _mm256_cvtepi32_epi64(_mm256_extracti128_si256(arg, 1)));
  }
  return k;
}

MVCNET_AVX2 int64_t view_max_pixels(const float* feats, int64_t view_stride, const bool* valid,
                                    int64_t mask_stride, int64_t views, int64_t pixels, int64_t C,
                                    float* pooled, int64_t* index) {
  const int64_t C8 = C / 8 * 8;
  const auto zero = _mm256_setzero_si256();
  for (int64_t k = 0; k < pixels; ++k) {
    for (int64_t c = 0; c < C8; c += 8) {
      auto best = _mm256_setzero_ps();
      auto arg = _mm256_set1_epi32(-1);
      for (int64_t v = 0; v < views; ++v) {
        if (!valid[v * mask_stride + k]) continue;  // one mask byte for all channels
        const auto x = _mm256_loadu_ps(feats + v * view_stride + k * C + c);
        const auto first = _mm256_cmpgt_epi32(zero, arg);
        const auto larger = _mm256_castps_si256(_mm256_cmp_ps(x, best, _CMP_GT_OQ));
        const auto nan = _mm256_castps_si256(_mm256_andnot_ps(
            _mm256_cmp_ps(best, best, _CMP_UNORD_Q), _mm256_cmp_ps(x, x, _CMP_UNORD_Q)));
        const auto take = _mm256_or_si256(first, _mm256_or_si256(larger, nan));
        best = _mm256_blendv_ps(best, x, _mm256_castsi256_ps(take));
        arg = _mm256_blendv_epi8(arg, _mm256_set1_epi32(static_cast<int>(v)), take);
      }
      _mm256_storeu_ps(pooled + k * C + c, best);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(index + k * C + c),
                          _mm256_cvtepi32_epi64(_mm256_castsi256_si128(arg)));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(index + k * C + c + 4),
                          _mm256_cvtepi32_epi64(_mm256_extracti128_si256(arg, 1)));
    }
  }
  return C8;
}

MVCNET_AVX2 int64_t view_max_backward(const float* grad, const int64_t* index, int64_t n,
                                      int64_t views, int64_t stride, float* grad_feats) {
  int64_t k = 0;
  const auto pick_low = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
  // Blocks small enough for L1, written one view at a time: the views' gradient planes
  // are often a multiple of 4 KiB apart, and interleaving stores to all of them thrashes.
  constexpr int64_t kBlock = 1024;
  for (; k + 8 <= n;) {
    const int64_t block_end = k + std::min<int64_t>(kBlock, (n - k) / 8 * 8);
    for (int64_t v = 0; v < views; ++v) {
      const auto view = _mm256_set1_epi32(static_cast<int>(v));
      float* out = grad_feats + v * stride;
      for (int64_t i = k; i < block_end; i += 8) {
        // Narrow the eight int64 indices to int32 lanes (they are in [-1, views)).
        const auto lo = _mm256_permutevar8x32_epi32(
            _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index + i)), pick_low);
        const auto hi = _mm256_permutevar8x32_epi32(
            _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index + i + 4)), pick_low);
        const auto m = _mm256_cmpeq_epi32(_mm256_permute2x128_si256(lo, hi, 0x20), view);
        _mm256_storeu_ps(out + i, _mm256_and_ps(_mm256_loadu_ps(grad + i), _mm256_castsi256_ps(m)));
      }
    }
    k = block_end;
  }
  return k;
}

}  // namespace mvcnet::ops::detail::avx2
