#include "warp_bilinear_avx2.h"

#include <immintrin.h>

#include <algorithm>
#include <cstring>

#define MVCNET_AVX2 __attribute__((target("avx2,fma")))

namespace mvcnet::ops::detail::avx2 {
namespace {

// In-register transpose of an 8x8 float block: r[i] holds row i, on return column i.
MVCNET_AVX2 inline void transpose8(__m256 r[8]) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 s0 = _mm256_shuffle_ps(t0, t2, 0x44), s1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const __m256 s2 = _mm256_shuffle_ps(t1, t3, 0x44), s3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const __m256 s4 = _mm256_shuffle_ps(t4, t6, 0x44), s5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const __m256 s6 = _mm256_shuffle_ps(t5, t7, 0x44), s7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  r[0] = _mm256_permute2f128_ps(s0, s4, 0x20);
  r[1] = _mm256_permute2f128_ps(s1, s5, 0x20);
  r[2] = _mm256_permute2f128_ps(s2, s6, 0x20);
  r[3] = _mm256_permute2f128_ps(s3, s7, 0x20);
  r[4] = _mm256_permute2f128_ps(s0, s4, 0x31);
  r[5] = _mm256_permute2f128_ps(s1, s5, 0x31);
  r[6] = _mm256_permute2f128_ps(s2, s6, 0x31);
  r[7] = _mm256_permute2f128_ps(s3, s7, 0x31);
}

constexpr int64_t B = kChannelBlock;  // channels per block: two vectors of 8

// Loads rows [c0, c0 + 16) x pixels [p, p + n) of planar data (n <= 8; channels >= C
// and pixels >= n read as 0) and stores them pixel-major into dst[px * 16 + c].
MVCNET_AVX2 void planar_to_interleaved(const float* planes, int64_t plane_stride, int64_t C,
                                       int64_t c0, int64_t p, int64_t n, float* dst) {
  for (int64_t half = 0; half < 2; ++half) {
    __m256 r[8];
    for (int64_t i = 0; i < 8; ++i) {
      const int64_t c = c0 + half * 8 + i;
      if (c >= C) {
        r[i] = _mm256_setzero_ps();
      } else if (n == 8) {
        r[i] = _mm256_loadu_ps(planes + c * plane_stride + p);
      } else {
        alignas(32) float tmp[8] = {};
        std::memcpy(tmp, planes + c * plane_stride + p, sizeof(float) * n);
        r[i] = _mm256_load_ps(tmp);
      }
    }
    transpose8(r);
    for (int64_t px = 0; px < n; ++px) _mm256_storeu_ps(dst + px * B + half * 8, r[px]);
  }
}

// The inverse: src[px * 16 + c] for px < n -> planes[c][p + px] for channels < C.
MVCNET_AVX2 void interleaved_to_planar(const float* src, int64_t n, int64_t C, int64_t c0,
                                       int64_t p, float* planes, int64_t plane_stride) {
  for (int64_t half = 0; half < 2; ++half) {
    __m256 r[8];
    for (int64_t px = 0; px < 8; ++px)
      r[px] = px < n ? _mm256_loadu_ps(src + px * B + half * 8) : _mm256_setzero_ps();
    transpose8(r);
    for (int64_t i = 0; i < 8; ++i) {
      const int64_t c = c0 + half * 8 + i;
      if (c >= C) break;
      if (n == 8) {
        _mm256_storeu_ps(planes + c * plane_stride + p, r[i]);
      } else {
        alignas(32) float tmp[8];
        _mm256_store_ps(tmp, r[i]);
        std::memcpy(planes + c * plane_stride + p, tmp, sizeof(float) * n);
      }
    }
  }
}

// Lanes [0, n) set: the channels of a block that exist.
MVCNET_AVX2 inline __m256i first_lanes(int64_t n) {
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(n)),
                            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}

// Channels [c0, c0 + 16) of one channels-last pixel into dst[0, 16) (channels >= C read
// as 0), and back (only channels < C written).
MVCNET_AVX2 inline void load_pixel_block(const float* pixel, int64_t C, int64_t c0, float* dst) {
  const int64_t n = std::min<int64_t>(B, C - c0);
  for (int64_t half = 0; half < 2; ++half) {
    const int64_t m = n - half * 8;
    const float* from = pixel + c0 + half * 8;
    _mm256_storeu_ps(dst + half * 8, m >= 8  ? _mm256_loadu_ps(from)
                                     : m > 0 ? _mm256_maskload_ps(from, first_lanes(m))
                                             : _mm256_setzero_ps());
  }
}

MVCNET_AVX2 inline void store_pixel_block(const float* src, int64_t C, int64_t c0, float* pixel) {
  const int64_t n = std::min<int64_t>(B, C - c0);
  for (int64_t half = 0; half < 2; ++half) {
    const int64_t m = n - half * 8;
    float* to = pixel + c0 + half * 8;
    if (m >= 8)
      _mm256_storeu_ps(to, _mm256_loadu_ps(src + half * 8));
    else if (m > 0)
      _mm256_maskstore_ps(to, first_lanes(m), _mm256_loadu_ps(src + half * 8));
  }
}

}  // namespace

MVCNET_AVX2 void warp_forward_block(const float* src, int64_t C, int64_t c0, int64_t Hs, int64_t Ws,
                                    const PaddedTap* taps, int64_t HW, float* out, float* scratch,
                                    bool channels_last) {
  const int64_t Wp = Ws + 2, Hp = Hs + 2;
  // Zero border, interior = the source block, channel-interleaved.
  std::memset(scratch, 0, sizeof(float) * Wp * B);
  std::memset(scratch + (Hp - 1) * Wp * B, 0, sizeof(float) * Wp * B);
  for (int64_t y = 0; y < Hs; ++y) {
    float* row = scratch + (y + 1) * Wp * B;
    std::memset(row, 0, sizeof(float) * B);
    std::memset(row + (Wp - 1) * B, 0, sizeof(float) * B);
    if (channels_last) {
      for (int64_t x = 0; x < Ws; ++x)
        load_pixel_block(src + (y * Ws + x) * C, C, c0, row + (x + 1) * B);
      continue;
    }
    for (int64_t x = 0; x < Ws; x += 8)
      planar_to_interleaved(src, Hs * Ws, C, c0, y * Ws + x, std::min<int64_t>(8, Ws - x),
                            row + (x + 1) * B);
  }
  alignas(32) float tile[8 * B];
  for (int64_t p = 0; p < HW; p += 8) {
    const int64_t n = std::min<int64_t>(8, HW - p);
    for (int64_t k = 0; k < n; ++k) {
      const PaddedTap t = taps[p + k];
      float* o = tile + k * B;
      if (t.corner < 0) {
        _mm256_store_ps(o, _mm256_setzero_ps());
        _mm256_store_ps(o + 8, _mm256_setzero_ps());
        continue;
      }
      const float* q = scratch + static_cast<int64_t>(t.corner) * B;
      const __m256 fx = _mm256_set1_ps(t.fx), fy = _mm256_set1_ps(t.fy);
      for (int64_t h = 0; h < 2; ++h) {
        const __m256 p00 = _mm256_loadu_ps(q + h * 8), p01 = _mm256_loadu_ps(q + B + h * 8);
        const __m256 p10 = _mm256_loadu_ps(q + Wp * B + h * 8);
        const __m256 p11 = _mm256_loadu_ps(q + Wp * B + B + h * 8);
        const __m256 top = _mm256_fmadd_ps(fx, _mm256_sub_ps(p01, p00), p00);
        const __m256 bottom = _mm256_fmadd_ps(fx, _mm256_sub_ps(p11, p10), p10);
        _mm256_store_ps(o + h * 8, _mm256_fmadd_ps(fy, _mm256_sub_ps(bottom, top), top));
      }
    }
    if (channels_last) {
      for (int64_t k = 0; k < n; ++k) store_pixel_block(tile + k * B, C, c0, out + (p + k) * C);
    } else {
      interleaved_to_planar(tile, n, C, c0, p, out, HW);
    }
  }
}

MVCNET_AVX2 void warp_backward_block(const float* grad_out, int64_t C, int64_t c0, int64_t Hs,
                                     int64_t Ws, const PaddedTap* taps, int64_t HW, float* grad_src,
                                     float* scratch, bool channels_last) {
  const int64_t Wp = Ws + 2, Hp = Hs + 2;
  std::memset(scratch, 0, sizeof(float) * Hp * Wp * B);
  alignas(32) float tile[8 * B];
  const __m256 one = _mm256_set1_ps(1.0f);
  for (int64_t p = 0; p < HW; p += 8) {
    const int64_t n = std::min<int64_t>(8, HW - p);
    if (channels_last)
      for (int64_t k = 0; k < n; ++k) load_pixel_block(grad_out + (p + k) * C, C, c0, tile + k * B);
    else
      planar_to_interleaved(grad_out, HW, C, c0, p, n, tile);
    for (int64_t k = 0; k < n; ++k) {
      const PaddedTap t = taps[p + k];
      if (t.corner < 0) continue;
      float* q = scratch + static_cast<int64_t>(t.corner) * B;
      const __m256 fx = _mm256_set1_ps(t.fx), fy = _mm256_set1_ps(t.fy);
      const __m256 gx = _mm256_sub_ps(one, fx), gy = _mm256_sub_ps(one, fy);
      const __m256 w00 = _mm256_mul_ps(gx, gy), w01 = _mm256_mul_ps(fx, gy);
      const __m256 w10 = _mm256_mul_ps(gx, fy), w11 = _mm256_mul_ps(fx, fy);
      for (int64_t h = 0; h < 2; ++h) {
        const __m256 g = _mm256_load_ps(tile + k * B + h * 8);
        float* a = q + h * 8;
        float* b = q + B + h * 8;
        float* c = q + Wp * B + h * 8;
        float* d = q + Wp * B + B + h * 8;
        _mm256_storeu_ps(a, _mm256_fmadd_ps(w00, g, _mm256_loadu_ps(a)));
        _mm256_storeu_ps(b, _mm256_fmadd_ps(w01, g, _mm256_loadu_ps(b)));
        _mm256_storeu_ps(c, _mm256_fmadd_ps(w10, g, _mm256_loadu_ps(c)));
        _mm256_storeu_ps(d, _mm256_fmadd_ps(w11, g, _mm256_loadu_ps(d)));
      }
    }
  }
  for (int64_t y = 0; y < Hs; ++y) {
    const float* row = scratch + ((y + 1) * Wp + 1) * B;
    if (channels_last) {
      for (int64_t x = 0; x < Ws; ++x)
        store_pixel_block(row + x * B, C, c0, grad_src + (y * Ws + x) * C);
      continue;
    }
    for (int64_t x = 0; x < Ws; x += 8)
      interleaved_to_planar(row + x * B, std::min<int64_t>(8, Ws - x), C, c0, y * Ws + x, grad_src,
                            Hs * Ws);
  }
}

}  // namespace mvcnet::ops::detail::avx2
