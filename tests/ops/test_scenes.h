// Small random RGB-D scenes and poses for the op tests.
#pragma once

#include <torch/torch.h>

#include <cmath>

namespace mvcnet::test {

inline torch::Tensor intrinsics(int64_t B, double fx, double fy, double cx, double cy,
                                torch::Dtype dtype = torch::kFloat) {
  auto K = torch::zeros({3, 3}, torch::kDouble);
  auto a = K.accessor<double, 2>();
  a[0][0] = fx;
  a[1][1] = fy;
  a[0][2] = cx;
  a[1][2] = cy;
  a[2][2] = 1;
  return K.unsqueeze(0).repeat({B, 1, 1}).to(dtype);
}

// Rotation about axis (x, y, z) by angle (rad) and translation t: a rigid 4x4.
inline torch::Tensor rigid(double ax, double ay, double az, double angle, double tx, double ty,
                           double tz) {
  const double n = std::sqrt(ax * ax + ay * ay + az * az);
  ax /= n, ay /= n, az /= n;
  const double c = std::cos(angle), s = std::sin(angle), C = 1 - c;
  auto T = torch::eye(4, torch::kDouble);
  auto a = T.accessor<double, 2>();
  a[0][0] = c + ax * ax * C, a[0][1] = ax * ay * C - az * s, a[0][2] = ax * az * C + ay * s;
  a[1][0] = ay * ax * C + az * s, a[1][1] = c + ay * ay * C, a[1][2] = ay * az * C - ax * s;
  a[2][0] = az * ax * C - ay * s, a[2][1] = az * ay * C + ax * s, a[2][2] = c + az * az * C;
  a[0][3] = tx, a[1][3] = ty, a[2][3] = tz;
  return T;
}

inline torch::Tensor random_pose(torch::Generator& gen) {
  auto r = torch::rand({7}, gen, torch::kDouble);
  auto p = r.accessor<double, 1>();
  return rigid(p[0] - 0.5, p[1] - 0.5, p[2] - 0.5, 0.15 * (p[3] - 0.5), 0.3 * (p[4] - 0.5),
               0.3 * (p[5] - 0.5), 0.2 * (p[6] - 0.5));
}

// Smooth random depth in [1, 4] m with a few holes (0) and NaNs, [B,1,H,W].
inline torch::Tensor random_depth(int64_t B, int64_t H, int64_t W, torch::Generator& gen,
                                  double hole_fraction = 0.05, torch::Dtype dtype = torch::kFloat) {
  auto coarse = torch::rand({B, 1, 4, 5}, gen, torch::kDouble) * 3 + 1;
  auto d =
      torch::nn::functional::interpolate(coarse, torch::nn::functional::InterpolateFuncOptions()
                                                     .size(std::vector<int64_t>{H, W})
                                                     .mode(torch::kBilinear)
                                                     .align_corners(true));
  auto holes = torch::rand({B, 1, H, W}, gen, torch::kDouble) < hole_fraction;
  d = d.masked_fill(holes, 0.0);
  auto nans = torch::rand({B, 1, H, W}, gen, torch::kDouble) < hole_fraction / 2;
  d = d.masked_fill(nans, std::nan(""));
  return d.to(dtype);
}

}  // namespace mvcnet::test
