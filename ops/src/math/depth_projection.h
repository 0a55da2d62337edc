// The per-pixel geometry of depth_warp_grid: a keyframe pixel (u, v) at depth Z maps to
// the source camera point X_src = Z * A [u v 1]^T + t, with A = R_src_key * K_key^-1,
// which K_src projects onto the source image; the occlusion test then compares the
// point's source depth with the measured source depth around it.
#pragma once

#include <cstdint>

#include "host_device.h"

namespace mvcnet::ops::detail {

// Pixels: a projection this close outside the source image's border counts as inside
// (absorbs the rounding of a point projected exactly onto the border).
constexpr double kInsideTolerance = 1e-6;

// One batch element's projection, row-major 3x3 matrices.
struct Projection {
  double A[9];  // R_src_key * K_key^-1
  double t[3];  // translation of T_src_key
  double K[9];  // K_src
};

// A [0 v 1]^T: the part of A [u v 1]^T shared by the whole keyframe row v.
struct RowRay {
  double x, y, z;
};

MVCNET_HOST_DEVICE inline RowRay row_ray(const Projection& P, double v) {
  return {P.A[1] * v + P.A[2], P.A[4] * v + P.A[5], P.A[7] * v + P.A[8]};
}

// Pixel u of the keyframe row with ray part r, at depth Z: writes its source pixel
// coordinates (us, vs) and returns its source depth Zs (not positive: behind the source
// camera, and then us, vs mean nothing).
MVCNET_HOST_DEVICE inline double project_to_source(const Projection& P, const RowRay& r, double u,
                                                   double Z, double& us, double& vs) {
  const double X = Z * (P.A[0] * u + r.x) + P.t[0];
  const double Y = Z * (P.A[3] * u + r.y) + P.t[1];
  const double Zs = Z * (P.A[6] * u + r.z) + P.t[2];
  const double inv = 1.0 / Zs;
  us = (P.K[0] * X + P.K[1] * Y) * inv + P.K[2];
  vs = (P.K[3] * X + P.K[4] * Y) * inv + P.K[5];
  return Zs;
}

// Whether keyframe depth Z (missing: 0 or NaN; infinite) projected to source depth Zs at
// (us, vs) is valid: in front of the source camera and inside its image [0, umax] x
// [0, vmax] (within kInsideTolerance). Comparisons are false for NaN.
MVCNET_HOST_DEVICE inline bool lands_in_source(double Z, double Zs, double us, double vs,
                                               double umax, double vmax) {
  return Z > 0 && Z < HUGE_VAL && Zs > 0 && us >= -kInsideTolerance &&
         us <= umax + kInsideTolerance && vs >= -kInsideTolerance && vs <= vmax + kInsideTolerance;
}

// A measured depth: finite and positive (0 or NaN mark a missing one).
MVCNET_HOST_DEVICE inline bool depth_measured(double z) { return is_finite(z) && z > 0; }

// Occluded when the source depth map (Hs x Ws) has a measurement around (us, vs) and none
// of the (up to four) measured neighbours agrees with the point's source depth z within
// tol * z. Missing source depth cannot prove an occlusion, so it keeps the point valid.
template <typename scalar_t>
MVCNET_HOST_DEVICE inline bool occluded(const scalar_t* dsrc, int64_t Hs, int64_t Ws, double us,
                                        double vs, double z, double tol) {
  const int64_t x0 = static_cast<int64_t>(::floor(us)), y0 = static_cast<int64_t>(::floor(vs));
  bool any = false;
  for (int64_t y = y0; y <= y0 + 1; ++y) {
    if (y < 0 || y >= Hs) continue;
    for (int64_t x = x0; x <= x0 + 1; ++x) {
      if (x < 0 || x >= Ws) continue;
      const double d = static_cast<double>(dsrc[y * Ws + x]);
      if (!depth_measured(d)) continue;
      if (::fabs(z - d) <= tol * z) return false;
      any = true;
    }
  }
  return any;
}

}  // namespace mvcnet::ops::detail
