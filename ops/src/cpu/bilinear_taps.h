// The four bilinear taps of a tile of output pixels, computed once and shared by all
// channels. Only valid pixels whose taps touch the source are listed, so the channel
// loops are branch-free and invalid pixels cost nothing.
#pragma once

#include <cmath>
#include <cstdint>

#include "grid_math.h"

namespace mvcnet::ops::detail {

constexpr int64_t kTile = 256;

template <typename scalar_t>
struct BilinearTaps {
  int64_t count = 0;
  int32_t pixel[kTile];    // offset of the output pixel inside the tile
  int64_t index[4][kTile]; // nw, ne, sw, se source offsets (clamped in-range)
  scalar_t weight[4][kTile];  // 0 for a tap outside the source

  // grid: [n,2] of the tile, valid: [n].
  void compute(const scalar_t* grid, const bool* valid, int64_t n, int64_t Hs, int64_t Ws) {
    count = 0;
    for (int64_t k = 0; k < n; ++k) {
      if (!valid[k]) continue;
      const scalar_t ix = unnormalize_coord(grid[2 * k], Ws);
      const scalar_t iy = unnormalize_coord(grid[2 * k + 1], Hs);
      // Also rejects NaN: no tap of such a point lies inside the source.
      if (!(ix > scalar_t(-1) && ix < scalar_t(Ws) && iy > scalar_t(-1) && iy < scalar_t(Hs)))
        continue;
      const scalar_t fx = std::floor(ix), fy = std::floor(iy);
      const int64_t x0 = static_cast<int64_t>(fx), y0 = static_cast<int64_t>(fy);
      const scalar_t e = ix - fx, w_ = scalar_t(1) - e;  // east / west weights
      const scalar_t s = iy - fy, n_ = scalar_t(1) - s;  // south / north weights
      const bool in_x0 = x0 >= 0, in_x1 = x0 + 1 < Ws, in_y0 = y0 >= 0, in_y1 = y0 + 1 < Hs;
      const int64_t cx0 = in_x0 ? x0 : 0, cx1 = in_x1 ? x0 + 1 : cx0;
      const int64_t cy0 = in_y0 ? y0 : 0, cy1 = in_y1 ? y0 + 1 : cy0;
      const int64_t c = count++;
      pixel[c] = static_cast<int32_t>(k);
      index[0][c] = cy0 * Ws + cx0;
      index[1][c] = cy0 * Ws + cx1;
      index[2][c] = cy1 * Ws + cx0;
      index[3][c] = cy1 * Ws + cx1;
      weight[0][c] = (in_y0 && in_x0) ? w_ * n_ : scalar_t(0);
      weight[1][c] = (in_y0 && in_x1) ? e * n_ : scalar_t(0);
      weight[2][c] = (in_y1 && in_x0) ? w_ * s : scalar_t(0);
      weight[3][c] = (in_y1 && in_x1) ? e * s : scalar_t(0);
    }
  }
};

}  // namespace mvcnet::ops::detail
