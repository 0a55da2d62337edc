// The bilinear taps of a tile of output pixels, computed once and shared by all
// channels. The taps are grid_sampler_2d's (bilinear, zeros padding, align_corners=True):
// a point reads the source when unnormalize_coord puts it inside (-1, Ws) x (-1, Hs),
// its top-left tap is the floor, and taps outside the source read 0. Pixels whose four
// taps lie inside the source (almost all valid ones) are described by their top-left
// tap and the fractional offsets, and interpolated with branch-free lerps; the few
// valid pixels at the border (some tap outside, or a source narrower than 2 pixels)
// carry four explicit taps with zero weight outside. A source with no pixels reads 0
// everywhere; the branch-free lerps run only on a source of at least 2x2 pixels, where
// even a non-interior pixel's dummy taps (corner 0) stay inside the plane.
#pragma once

#include <cstdint>

#include "grid_math.h"
#include "host_device.h"

namespace mvcnet::ops::detail {

constexpr int64_t kTile = 1024;

template <typename scalar_t>
struct BilinearTaps {
  int64_t n = 0;         // pixels in the tile
  bool lerp_ok = false;  // source at least 2x2: corner + Ws + 1 stays inside the plane
  // Dense over the tile; interior[k] false means "not interpolated here" (the output
  // is 0 unless k is a border pixel), with corner 0 and fractions 0 so reads are safe.
  int32_t corner[kTile];
  scalar_t fx[kTile], fy[kTile];
  bool interior[kTile];
  int64_t n_interior = 0;
  int32_t interior_pixel[kTile];
  int64_t n_border = 0;
  int32_t border_pixel[kTile];
  int32_t border_index[4][kTile];  // nw, ne, sw, se (clamped inside; weight 0 if outside)
  scalar_t border_weight[4][kTile];

  // grid: [n,2] of the tile, valid: [n].
  MVCNET_HOST_DEVICE void compute(const scalar_t* grid, const bool* valid, int64_t n_pixels,
                                  int64_t Hs, int64_t Ws) {
    n = n_pixels;
    n_interior = n_border = 0;
    lerp_ok = Hs >= 2 && Ws >= 2;
    const bool empty = Hs <= 0 || Ws <= 0;
    for (int64_t k = 0; k < n; ++k) {
      corner[k] = 0;
      fx[k] = fy[k] = scalar_t(0);
      interior[k] = false;
      const scalar_t ix = unnormalize_coord(grid[2 * k], Ws);
      const scalar_t iy = unnormalize_coord(grid[2 * k + 1], Hs);
      // Also rejects NaN: no tap of such a point lies inside the source.
      if (empty || !(valid[k] && ix > scalar_t(-1) && ix < scalar_t(Ws) && iy > scalar_t(-1) &&
                     iy < scalar_t(Hs)))
        continue;
      const scalar_t flx = ::floor(ix), fly = ::floor(iy);
      const int64_t x0 = static_cast<int64_t>(flx), y0 = static_cast<int64_t>(fly);
      const scalar_t e = ix - flx, s = iy - fly;
      if (lerp_ok && x0 >= 0 && x0 + 1 < Ws && y0 >= 0 && y0 + 1 < Hs) {
        corner[k] = static_cast<int32_t>(y0 * Ws + x0);
        fx[k] = e;
        fy[k] = s;
        interior[k] = true;
        interior_pixel[n_interior++] = static_cast<int32_t>(k);
        continue;
      }
      const bool in_x0 = x0 >= 0, in_x1 = x0 + 1 < Ws, in_y0 = y0 >= 0, in_y1 = y0 + 1 < Hs;
      const int64_t cx0 = in_x0 ? x0 : x0 + 1, cx1 = in_x1 ? x0 + 1 : x0;
      const int64_t cy0 = in_y0 ? y0 : y0 + 1, cy1 = in_y1 ? y0 + 1 : y0;
      const int64_t j = n_border++;
      border_pixel[j] = static_cast<int32_t>(k);
      border_index[0][j] = static_cast<int32_t>(cy0 * Ws + cx0);
      border_index[1][j] = static_cast<int32_t>(cy0 * Ws + cx1);
      border_index[2][j] = static_cast<int32_t>(cy1 * Ws + cx0);
      border_index[3][j] = static_cast<int32_t>(cy1 * Ws + cx1);
      const scalar_t w_ = scalar_t(1) - e, n_ = scalar_t(1) - s;
      border_weight[0][j] = (in_y0 && in_x0) ? w_ * n_ : scalar_t(0);
      border_weight[1][j] = (in_y0 && in_x1) ? e * n_ : scalar_t(0);
      border_weight[2][j] = (in_y1 && in_x0) ? w_ * s : scalar_t(0);
      border_weight[3][j] = (in_y1 && in_x1) ? e * s : scalar_t(0);
    }
  }

  // out[k] for every pixel of the tile from one source channel plane.
  MVCNET_HOST_DEVICE void gather(const scalar_t* src, int64_t Ws, scalar_t* out) const {
    if (!lerp_ok)
      for (int64_t k = 0; k < n; ++k) out[k] = scalar_t(0);
    for (int64_t k = 0; lerp_ok && k < n; ++k) {
      const scalar_t* p = src + corner[k];
      const scalar_t top = p[0] + fx[k] * (p[1] - p[0]);
      const scalar_t bottom = p[Ws] + fx[k] * (p[Ws + 1] - p[Ws]);
      const scalar_t v = top + fy[k] * (bottom - top);
      out[k] = interior[k] ? v : scalar_t(0);
    }
    for (int64_t j = 0; j < n_border; ++j)
      out[border_pixel[j]] = border_weight[0][j] * src[border_index[0][j]] +
                             border_weight[1][j] * src[border_index[1][j]] +
                             border_weight[2][j] * src[border_index[2][j]] +
                             border_weight[3][j] * src[border_index[3][j]];
  }

  // grad_src += the transpose of gather, for one channel. One pass per tap: neighbouring
  // pixels share taps (the north-east tap of one is the north-west tap of the next),
  // and interleaving the four updates would chain each on the previous store.
  MVCNET_HOST_DEVICE void scatter(const scalar_t* grad, int64_t Ws, scalar_t* grad_src) const {
    const int32_t* ks = interior_pixel;
    for (int64_t j = 0; j < n_interior; ++j) {
      const int32_t k = ks[j];
      grad_src[corner[k]] += (1 - fx[k]) * (1 - fy[k]) * grad[k];
    }
    for (int64_t j = 0; j < n_interior; ++j) {
      const int32_t k = ks[j];
      grad_src[corner[k] + 1] += fx[k] * (1 - fy[k]) * grad[k];
    }
    for (int64_t j = 0; j < n_interior; ++j) {
      const int32_t k = ks[j];
      grad_src[corner[k] + Ws] += (1 - fx[k]) * fy[k] * grad[k];
    }
    for (int64_t j = 0; j < n_interior; ++j) {
      const int32_t k = ks[j];
      grad_src[corner[k] + Ws + 1] += fx[k] * fy[k] * grad[k];
    }
    for (int64_t j = 0; j < n_border; ++j) {
      const scalar_t g = grad[border_pixel[j]];
      for (int t = 0; t < 4; ++t) grad_src[border_index[t][j]] += border_weight[t][j] * g;
    }
  }
};

}  // namespace mvcnet::ops::detail
