// The per-cell arithmetic of the two block poolings, shared by every backend: pool_grid's
// coarse cell (the mean of its fine cells, valid only when all are) and its gradient's
// share, and stochastic_label_pool's draw of one block. Ceil mode: border blocks hold
// the fine cells that exist.
#pragma once

#include <cstdint>

#include "counter_hash.h"
#include "grid_math.h"
#include "host_device.h"

namespace mvcnet::ops::detail {

MVCNET_HOST_DEVICE inline int64_t min_i64(int64_t a, int64_t b) { return a < b ? a : b; }

// Coarse cell (yc, xc) of batch element b of grid [B,H,W,2] / valid [B,H,W] at factor f:
// writes its two coordinates (kInvalidGrid when a fine cell is invalid), returns valid.
template <typename scalar_t>
MVCNET_HOST_DEVICE inline bool pool_grid_cell(const scalar_t* g, const bool* v, int64_t b,
                                              int64_t H, int64_t W, int64_t f, int64_t yc,
                                              int64_t xc, scalar_t* out) {
  const int64_t y1 = min_i64(H, (yc + 1) * f), x1 = min_i64(W, (xc + 1) * f);
  bool all_valid = true;
  scalar_t sx = 0, sy = 0;
  for (int64_t y = yc * f; y < y1 && all_valid; ++y)
    for (int64_t x = xc * f; x < x1; ++x) {
      const int64_t p = (b * H + y) * W + x;
      if (!v[p]) {
        all_valid = false;
        break;
      }
      sx += g[2 * p];
      sy += g[2 * p + 1];
    }
  const scalar_t n = scalar_t((y1 - yc * f) * (x1 - xc * f));
  out[0] = all_valid ? sx / n : scalar_t(kInvalidGrid);
  out[1] = all_valid ? sy / n : scalar_t(kInvalidGrid);
  return all_valid;
}

// d coarse / d fine of fine cell (y, x): 1 / (the cells of its block) where its coarse
// cell is valid, else 0.
template <typename scalar_t>
MVCNET_HOST_DEVICE inline scalar_t pool_grid_share(bool coarse_valid, int64_t H, int64_t W,
                                                   int64_t f, int64_t y, int64_t x) {
  const int64_t yc = y / f, xc = x / f;
  const int64_t bh = min_i64(H, (yc + 1) * f) - yc * f, bw = min_i64(W, (xc + 1) * f) - xc * f;
  return coarse_valid ? scalar_t(1) / scalar_t(bh * bw) : scalar_t(0);
}

// The label of block (yc, xc) of one image `base` [H,W]: a non-void pixel of it drawn by
// splitmix64(key ^ i) (i: the block's index in the whole output), void if all are void.
MVCNET_HOST_DEVICE inline int64_t label_pool_cell(const int64_t* base, int64_t H, int64_t W,
                                                  int64_t f, int64_t yc, int64_t xc,
                                                  int64_t void_label, uint64_t key, int64_t i) {
  const int64_t y0 = yc * f, y1 = min_i64(H, y0 + f), x0 = xc * f, x1 = min_i64(W, x0 + f);
  uint64_t n = 0;
  for (int64_t y = y0; y < y1; ++y)
    for (int64_t x = x0; x < x1; ++x) n += base[y * W + x] != void_label;
  if (n == 0) return void_label;
  uint64_t k = uniform_below(splitmix64(key ^ static_cast<uint64_t>(i)), n);
  for (int64_t y = y0; y < y1; ++y)
    for (int64_t x = x0; x < x1; ++x) {
      const int64_t l = base[y * W + x];
      if (l != void_label && k-- == 0) return l;
    }
  return void_label;  // not reached: k < n
}

}  // namespace mvcnet::ops::detail
