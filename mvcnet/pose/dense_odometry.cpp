#include "mvcnet/pose/dense_odometry.h"

#include <ATen/Parallel.h>
#include <opencv2/imgproc.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "mvcnet_cpu/cpu_features.h"

namespace mvcnet::pose {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// Below this rotation angle (radians) se3_exp takes the series' first-order terms: the
// closed form divides by theta^3. This project's choice, a guard against that division.
constexpr double kSmallRotationAngle = 1e-10;
// Depths within this fraction of the block's nearest one are one surface: averaged when
// downsampling, interpolated (with a gradient) for the geometric residual. This
// project's choice: it keeps a surface from being invented across a depth edge.
constexpr float kSameSurfaceDepthRatio = 0.05f;
constexpr float kAboveAnyDepth = 1e30f;  // metres: the start of a search for the nearest
// A reference point gets a geometric residual where its left and right, and its upper and
// lower, depth neighbours differ by less than this fraction of its depth. This project's
// choice: at a depth edge the depth gradient the residual's Jacobian uses is meaningless.
constexpr double kSmoothDepthStepRatio = 0.1;
// finest_level = -1 stops at the first level at most this wide: dvo_slam aligns 640x480
// frames down to its level 1 (DenseTracker::Config LastLevel = 1), i.e. 320x240, and
// here finer levels cost 4x and gained nothing on the TUM frames (docs/design.md, Pose).
constexpr int kFinestLevelMaxWidth = 320;
// The t-distribution's scale matrix before any estimate: 0.1^2 on the diagonal for both
// residuals (intensity in [0, 1], depth in metres). This project's choice; it stays only
// where too few points are there to estimate the scale from (kMinScalePoints).
constexpr double kInitialScaleVariance = 1e-2;
// Added to the estimated scale's diagonal so that it stays invertible when the residuals
// vanish (identical frames). This project's choice.
constexpr double kScaleRegularization = 1e-10;
// The scale is re-estimated from the two-residual points when there are more than this
// many, else from the intensity-only ones, else kept. This project's choice: no scale
// from a handful of points.
constexpr int kMinScalePoints = 10;
// Weighted fixed-point steps of the scale after the plain moment, before the first
// iteration of the descent. This project's choice.
constexpr int kInitialScaleSteps = 2;
// Fewer valid residuals than this end a level's iterations: the 6-dimensional increment
// is not determined (dvo_slam: n < 6, TerminationCriteria::TooFewConstraints).
constexpr int kMinResidualsPerStep = 6;
// A frame's |depth_delay| above this (seconds) is refused. This project's choice, far
// above a Kinect's (TUM fr1: 12-20 ms): it guards against delays no sensor has (frames
// associated wrongly, times in another unit).
constexpr double kMaxDepthDelay = 1;
// at::parallel_for grain sizes, this project's choice. A pass sums its points per task,
// so changing the point grain can move the results' last bits.
constexpr int64_t kRowsPerTask = 16;
constexpr int64_t kPointsPerTask = 2048;

// SE(3) exponential of a twist (v, w).
geometry::Pose se3_exp(const Vec6& xi) {
  const Eigen::Vector3d v = xi.head<3>(), w = xi.tail<3>();
  const double theta = w.norm();
  Eigen::Matrix3d w_hat;  // [w]x
  w_hat << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity(), V = Eigen::Matrix3d::Identity();
  if (theta > kSmallRotationAngle) {
    const double a = std::sin(theta) / theta, b = (1 - std::cos(theta)) / (theta * theta),
                 c = (theta - std::sin(theta)) / (theta * theta * theta);
    R += a * w_hat + b * w_hat * w_hat;
    V += b * w_hat + c * w_hat * w_hat;
  } else {
    R += w_hat;
    V += 0.5 * w_hat;
  }
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() = R;
  T.translation() = V * v;
  return T;
}

// One pyramid level of a frame.
struct Image {
  cv::Mat intensity, depth;  // CV_32F
  geometry::Pinhole camera;
};

// 2x2 mean for intensity; depth averaged over the block's valid values when they agree
// (within kSameSurfaceDepthRatio), else the nearest one, so no surface is invented across
// an edge.
Image downsample(const Image& fine) {
  Image coarse;
  const int width = (fine.intensity.cols + 1) / 2, height = (fine.intensity.rows + 1) / 2;
  coarse.camera = fine.camera.resized(width, height);
  coarse.intensity.create(height, width, CV_32F);
  coarse.depth.create(height, width, CV_32F);
  at::parallel_for(0, height, kRowsPerTask, [&](int64_t y_begin, int64_t y_end) {
    for (int64_t y = y_begin; y < y_end; ++y) {
      const int y_top = int(2 * y), y_bottom = std::min(y_top + 1, fine.intensity.rows - 1);
      const float *intensity_top = fine.intensity.ptr<float>(y_top),
                  *intensity_bottom = fine.intensity.ptr<float>(y_bottom);
      const float *depth_top = fine.depth.ptr<float>(y_top),
                  *depth_bottom = fine.depth.ptr<float>(y_bottom);
      float *intensity_out = coarse.intensity.ptr<float>(int(y)),
            *depth_out = coarse.depth.ptr<float>(int(y));
      for (int x = 0; x < width; ++x) {
        const int x_left = 2 * x, x_right = std::min(x_left + 1, fine.intensity.cols - 1);
        intensity_out[x] = 0.25f * (intensity_top[x_left] + intensity_top[x_right] +
                                    intensity_bottom[x_left] + intensity_bottom[x_right]);
        float depth_sum = 0, depth_min = kAboveAnyDepth, depth_max = 0;
        int valid_depths = 0;
        for (const float z :
             {depth_top[x_left], depth_top[x_right], depth_bottom[x_left], depth_bottom[x_right]})
          if (z > 0) {
            depth_sum += z;
            depth_min = std::min(depth_min, z);
            depth_max = std::max(depth_max, z);
            ++valid_depths;
          }
        depth_out[x] = valid_depths == 0
                           ? 0.0f
                           : (depth_max - depth_min < kSameSurfaceDepthRatio * depth_min
                                  ? depth_sum / valid_depths
                                  : depth_min);
      }
    }
  });
  return coarse;
}

std::vector<Image> pyramid(const RgbdFrame& frame, int level_count, int min_level_size) {
  std::vector<Image> levels{{frame.intensity, frame.depth, frame.camera}};
  while (int(levels.size()) < level_count &&
         std::min(levels.back().intensity.cols, levels.back().intensity.rows) / 2 >= min_level_size)
    levels.push_back(downsample(levels.back()));
  return levels;
}

inline bool bilinear(const cv::Mat& image, double x, double y, float& value) {
  const int column = int(std::floor(x)), row = int(std::floor(y));
  if (column < 0 || row < 0 || column + 1 >= image.cols || row + 1 >= image.rows) return false;
  const float a = float(x - column), b = float(y - row);  // the fractions along x and y
  const float* row0 = image.ptr<float>(row) + column;
  const float* row1 = image.ptr<float>(row + 1) + column;
  value = (1 - b) * ((1 - a) * row0[0] + a * row0[1]) + b * ((1 - a) * row1[0] + a * row1[1]);
  return true;
}

// Bilinear depth and its gradient (d/dx, d/dy) where the 2x2 footprint is a smooth surface.
inline bool bilinear_depth(const cv::Mat& depth_map, double x, double y, float& depth,
                           float& ddepth_dx, float& ddepth_dy) {
  const int column = int(std::floor(x)), row = int(std::floor(y));
  if (column < 0 || row < 0 || column + 1 >= depth_map.cols || row + 1 >= depth_map.rows)
    return false;
  const float a = float(x - column), b = float(y - row);
  const float* row0 = depth_map.ptr<float>(row) + column;
  const float* row1 = depth_map.ptr<float>(row + 1) + column;
  const float nearest = std::min(std::min(row0[0], row0[1]), std::min(row1[0], row1[1]));
  const float farthest = std::max(std::max(row0[0], row0[1]), std::max(row1[0], row1[1]));
  if (!(nearest > 0) || farthest - nearest > kSameSurfaceDepthRatio * nearest) return false;
  depth = (1 - b) * ((1 - a) * row0[0] + a * row0[1]) + b * ((1 - a) * row1[0] + a * row1[1]);
  ddepth_dx = (1 - b) * (row0[1] - row0[0]) + b * (row1[1] - row1[0]);
  ddepth_dy = (1 - a) * (row1[0] - row0[0]) + a * (row1[1] - row0[1]);
  return true;
}

}  // namespace

// Per level: the reference's points and their photometric terms (intensity and its
// Jacobian, for the inverse compositional step), allocated once and reused.
struct PointTerms {
  float X, Y, Z;  // in the reference colour camera
  float intensity;
  float jacobian_intensity[6];  // d intensity residual / d xi at the reference
  float normal[3];              // unit surface normal in the reference colour camera (joint)
  uint8_t usable;               // projects inside the reference image
  uint8_t uses_depth;           // has a smooth depth neighbourhood: geometric residual used
};

class ReferenceFrame {
 public:
  struct Level {
    geometry::Pinhole camera;
    cv::Mat intensity;                           // reference intensity at this level
    std::vector<Eigen::Vector3d> depth_points;   // back-projected depth pixels (depth camera)
    std::vector<std::pair<int, int>> pixels;     // their (u, v)
    std::vector<uint8_t> smooth_depth;           // their depth neighbourhood is smooth
    std::vector<Eigen::Vector3f> depth_normals;  // their unit normals (depth camera; 0 if rough)
    std::vector<PointTerms> points;
    bool placed_in_sync = false;  // points == depth_points, photometric terms at the pixels
    // Moves the points by T_color_depth and samples the reference intensity and its
    // gradient where they project: the reference side of the photometric residual.
    void place(const geometry::Pose& T_color_depth, bool in_sync);
  };
  std::vector<Level> levels;
  int points_with_depth = 0;  // at the finest level used
};

void ReferenceFrame::Level::place(const geometry::Pose& T_color_depth, bool in_sync) {
  const double fx = camera.fx, fy = camera.fy, cx = camera.cx, cy = camera.cy;
  const Eigen::Matrix3f R_color_depth = T_color_depth.rotation().cast<float>();  // for normals
  points.resize(depth_points.size());
  at::parallel_for(
      0, int64_t(depth_points.size()), kPointsPerTask, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
          PointTerms& terms = points[i];
          const Eigen::Vector3d P =
              in_sync ? depth_points[i] : Eigen::Vector3d(T_color_depth * depth_points[i]);
          const double Z = P.z();
          float intensity_center, intensity_left, intensity_right, intensity_up, intensity_down;
          if (in_sync) {  // at the pixel itself
            const auto [u, v] = pixels[i];
            intensity_center = intensity.at<float>(v, u);
            intensity_left = intensity.at<float>(v, u - 1);
            intensity_right = intensity.at<float>(v, u + 1);
            intensity_up = intensity.at<float>(v - 1, u);
            intensity_down = intensity.at<float>(v + 1, u);
            terms.usable = 1;
          } else {
            const double x = fx * P.x() / Z + cx, y = fy * P.y() / Z + cy;
            terms.usable = Z > 0 && bilinear(intensity, x, y, intensity_center) &&
                           bilinear(intensity, x - 1, y, intensity_left) &&
                           bilinear(intensity, x + 1, y, intensity_right) &&
                           bilinear(intensity, x, y - 1, intensity_up) &&
                           bilinear(intensity, x, y + 1, intensity_down);
            if (!terms.usable) continue;
          }
          // Central differences.
          const double gradient_x = 0.5 * (intensity_right - intensity_left),
                       gradient_y = 0.5 * (intensity_down - intensity_up);
          // Photometric Jacobian: gradient x projection Jacobian x d(exp(xi) P)/d xi.
          const double inverse_depth = 1.0 / Z, gradient_x_fx = gradient_x * fx * inverse_depth,
                       gradient_y_fy = gradient_y * fy * inverse_depth;
          const double gradient_z =
              -(gradient_x_fx * P.x() + gradient_y_fy * P.y()) * inverse_depth;
          const Eigen::Vector3d dI_dP(gradient_x_fx, gradient_y_fy, gradient_z);  // d I / d P
          terms.X = float(P.x()), terms.Y = float(P.y()), terms.Z = float(Z);
          terms.intensity = intensity_center;
          float* J = terms.jacobian_intensity;
          J[0] = float(dI_dP.x()), J[1] = float(dI_dP.y()), J[2] = float(dI_dP.z());
          J[3] = float(dI_dP.z() * P.y() - dI_dP.y() * P.z());
          J[4] = float(dI_dP.x() * P.z() - dI_dP.z() * P.x());
          J[5] = float(dI_dP.y() * P.x() - dI_dP.x() * P.y());
          terms.uses_depth = smooth_depth[i];
          const Eigen::Vector3f normal =
              in_sync ? depth_normals[i] : Eigen::Vector3f(R_color_depth * depth_normals[i]);
          terms.normal[0] = normal.x(), terms.normal[1] = normal.y(), terms.normal[2] = normal.z();
        }
      });
  placed_in_sync = in_sync;
}

struct PyramidCache {
  cv::Mat intensity, depth;  // holding the buffers keeps their addresses from being reused
  std::vector<Image> pyramid;
  bool holds(const RgbdFrame& frame) const {
    return !pyramid.empty() && frame.intensity.data == intensity.data &&
           frame.depth.data == depth.data && frame.intensity.size() == intensity.size() &&
           frame.depth.size() == depth.size();
  }
};

namespace {

// What one pass over a level's points gathers at the current pose: the normal
// equations, the robust cost, and the second moments the t-distribution's scale is
// re-estimated from.
struct Accumulation {
  double hessian_upper[21] = {};  // J^T W J, upper triangle, row by row
  double gradient[6] = {};        // J^T W r
  double cost = 0;                // sum of (nu + k) m / (nu + m) under the cost scale
  // Weighted moment (r_I r_I, r_I r_Z, r_Z r_Z) of the two-residual points, and their count.
  double pair_moment[3] = {}, pair_count = 0;
  double intensity_moment = 0, intensity_count = 0;  // ... of the intensity-only points
  int valid_residuals = 0;                           // points with a residual (one or two)
  void add(const Accumulation& other) {
    for (int k = 0; k < 21; ++k) hessian_upper[k] += other.hessian_upper[k];
    for (int k = 0; k < 6; ++k) gradient[k] += other.gradient[k];
    cost += other.cost;
    for (int k = 0; k < 3; ++k) pair_moment[k] += other.pair_moment[k];
    pair_count += other.pair_count;
    intensity_moment += other.intensity_moment;
    intensity_count += other.intensity_count;
    valid_residuals += other.valid_residuals;
  }
  Mat6 hessian() const {
    Mat6 h;
    for (int p = 0, k = 0; p < 6; ++p)
      for (int q = p; q < 6; ++q, ++k) h(p, q) = h(q, p) = hessian_upper[k];
    return h;
  }
};

struct PassInput {
  const std::vector<PointTerms>* points;
  const Image* current;
  geometry::Pose T_cur_ref;           // reference -> current colour camera
  geometry::Pose T_depth_color;       // current colour -> current depth camera
  bool depth_delayed;                 // T_depth_color differs from the identity
  Eigen::Matrix2d scale_matrix;       // the t-distribution's scale, for the weights
  Eigen::Matrix2d cost_scale_matrix;  // ... for the cost (fixed per level)
  double nu, occlusion_ratio;
  bool point_to_plane;              // the geometric residual is r_G (Objective::kJoint), else r_Z
  double geometric_weight;          // OdometryOptions::geometric_weight (point to plane only)
  bool weighted, normal_equations;  // false, false: a plain moment, to start the scale
};

// What every point of a pass shares, in the precision the loop uses.
struct PassConstants {
  Eigen::Matrix3f R_cur_ref, R_depth_color, R_depth_ref;
  Eigen::Vector3f t_cur_ref, t_depth_color, t_depth_ref;  // t_depth_ref: of T_depth_color T_cur_ref
  float fx, fy, cx, cy;
  float occlusion_depth_ratio;  // a current depth below this fraction of the point's hides it
  Eigen::Matrix2d scale_matrix_inverse, cost_scale_matrix_inverse;
  // 1 / scale(0, 0): the inverse scale of intensity-only points.
  double nu, intensity_scale_inverse, cost_intensity_scale_inverse;
  explicit PassConstants(const PassInput& pass)
      : R_cur_ref(pass.T_cur_ref.rotation().cast<float>()),
        R_depth_color(pass.T_depth_color.rotation().cast<float>()),
        R_depth_ref(R_depth_color * R_cur_ref),
        t_cur_ref(pass.T_cur_ref.translation().cast<float>()),
        t_depth_color(pass.T_depth_color.translation().cast<float>()),
        t_depth_ref(R_depth_color * t_cur_ref + t_depth_color),
        fx(float(pass.current->camera.fx)),
        fy(float(pass.current->camera.fy)),
        cx(float(pass.current->camera.cx)),
        cy(float(pass.current->camera.cy)),
        occlusion_depth_ratio(float(1 - pass.occlusion_ratio)),
        scale_matrix_inverse(weighted_inverse(pass, pass.scale_matrix)),
        cost_scale_matrix_inverse(weighted_inverse(pass, pass.cost_scale_matrix)),
        nu(pass.nu),
        intensity_scale_inverse(1.0 / pass.scale_matrix(0, 0)),
        cost_intensity_scale_inverse(1.0 / pass.cost_scale_matrix(0, 0)) {}
  // D S^-1 D with D = diag(1, sqrt(geometric_weight)) for the point-to-plane residual.
  static Eigen::Matrix2d weighted_inverse(const PassInput& pass, const Eigen::Matrix2d& S) {
    Eigen::Matrix2d inverse = S.inverse();
    if (pass.point_to_plane) {
      const double root = std::sqrt(pass.geometric_weight);
      inverse(0, 1) *= root, inverse(1, 0) *= root, inverse(1, 1) *= pass.geometric_weight;
    }
    return inverse;
  }
};

// Points [begin, end) of a pass: residuals r_I = I_cur(pi(T P)) - I_ref(P) and
// r_Z = Z_cur(pi(T P)) - (T P)_z (or r_G = n . (T^-1 q - P), q the current depth's point
// there), weights (nu + k) / (nu + r^T S^-1 r) for k residuals.
__attribute__((always_inline)) inline Accumulation accumulate_points(const PassInput& pass,
                                                                     const PassConstants& constants,
                                                                     int64_t begin, int64_t end) {
  const auto& points = *pass.points;
  const Image& current = *pass.current;
  const auto &R_cur_ref = constants.R_cur_ref, &R_depth_color = constants.R_depth_color,
             &R_depth_ref = constants.R_depth_ref;
  const auto &t_cur_ref = constants.t_cur_ref, &t_depth_color = constants.t_depth_color,
             &t_depth_ref = constants.t_depth_ref;
  const float fx = constants.fx, fy = constants.fy, cx = constants.cx, cy = constants.cy,
              occlusion_depth_ratio = constants.occlusion_depth_ratio;
  const auto &S_inverse = constants.scale_matrix_inverse,
             &S_cost_inverse = constants.cost_scale_matrix_inverse;
  const double nu = constants.nu, intensity_scale_inverse = constants.intensity_scale_inverse,
               cost_intensity_scale_inverse = constants.cost_intensity_scale_inverse;
  Accumulation sums;
  for (int64_t i = begin; i < end; ++i) {
    const PointTerms& terms = points[i];
    if (!terms.usable) continue;
    const Eigen::Vector3f P_ref(terms.X, terms.Y, terms.Z);
    const Eigen::Vector3f P_cur = R_cur_ref * P_ref + t_cur_ref;
    if (P_cur.z() <= 0) continue;
    const float inverse_z = 1.0f / P_cur.z();
    const double x = fx * P_cur.x() * inverse_z + cx, y = fy * P_cur.y() * inverse_z + cy;
    float intensity_cur;
    if (!bilinear(current.intensity, x, y, intensity_cur)) continue;
    const double r_I = intensity_cur - terms.intensity;  // the photometric residual
    double r_Z = 0, jacobian_depth[6];  // the geometric one: r_Z, or r_G (point_to_plane)
    bool has_depth_residual = false;
    if (terms.uses_depth) {
      // The point in the current depth camera (at the depth image's instant).
      const Eigen::Vector3f P_depth =
          pass.depth_delayed ? Eigen::Vector3f(R_depth_color * P_cur + t_depth_color) : P_cur;
      const float inverse_z_depth = pass.depth_delayed ? 1.0f / P_depth.z() : inverse_z;
      const double x_depth = pass.depth_delayed ? fx * P_depth.x() * inverse_z_depth + cx : x;
      const double y_depth = pass.depth_delayed ? fy * P_depth.y() * inverse_z_depth + cy : y;
      float depth_cur, ddepth_dx, ddepth_dy;
      if (P_depth.z() > 0 &&
          bilinear_depth(current.depth, x_depth, y_depth, depth_cur, ddepth_dx, ddepth_dy)) {
        // Something nearer hides the point.
        if (depth_cur < occlusion_depth_ratio * P_depth.z()) continue;
        has_depth_residual = true;
        if (pass.point_to_plane) {
          // q, the current depth's point, moved into the reference camera: s = T^-1 q.
          const Eigen::Vector3f q(depth_cur * (float(x_depth) - cx) / fx,
                                  depth_cur * (float(y_depth) - cy) / fy, depth_cur);
          const Eigen::Vector3f s = R_depth_ref.transpose() * (q - t_depth_ref);
          const Eigen::Vector3f n(terms.normal[0], terms.normal[1], terms.normal[2]);
          r_Z = n.dot(s - P_ref);
          // With T' = T exp(d), s(d) = exp(-d) s: d r_G / d d = [-n, -(s x n)], the
          // association q held fixed (as ICP does).
          const Eigen::Vector3f s_cross_n = s.cross(n);
          jacobian_depth[0] = -n.x(), jacobian_depth[1] = -n.y(), jacobian_depth[2] = -n.z();
          jacobian_depth[3] = -s_cross_n.x(), jacobian_depth[4] = -s_cross_n.y(),
          jacobian_depth[5] = -s_cross_n.z();
        } else {
          r_Z = depth_cur - P_depth.z();
          // d r_Z / d xi for the reference-side increment: dr/dP' (-Rc R) [I | -[P]x],
          // with Rc = R_depth_color held fixed.
          const Eigen::RowVector3f dr_dP(
              ddepth_dx * fx * inverse_z_depth, ddepth_dy * fy * inverse_z_depth,
              -(ddepth_dx * fx * P_depth.x() + ddepth_dy * fy * P_depth.y()) * inverse_z_depth *
                      inverse_z_depth -
                  1);
          const Eigen::RowVector3f dr_dP_ref = dr_dP * R_depth_ref;
          jacobian_depth[0] = dr_dP_ref(0), jacobian_depth[1] = dr_dP_ref(1),
          jacobian_depth[2] = dr_dP_ref(2);
          jacobian_depth[3] = dr_dP_ref(2) * P_ref.y() - dr_dP_ref(1) * P_ref.z();
          jacobian_depth[4] = dr_dP_ref(0) * P_ref.z() - dr_dP_ref(2) * P_ref.x();
          jacobian_depth[5] = dr_dP_ref(1) * P_ref.x() - dr_dP_ref(0) * P_ref.y();
        }
      }
    }
    ++sums.valid_residuals;
    const float* jacobian_intensity = terms.jacobian_intensity;
    if (has_depth_residual) {
      const double squared_mahalanobis =
          r_I * (S_inverse(0, 0) * r_I + 2 * S_inverse(0, 1) * r_Z) + S_inverse(1, 1) * r_Z * r_Z;
      const double weight = pass.weighted ? (nu + 2) / (nu + squared_mahalanobis) : 1.0;
      sums.pair_moment[0] += weight * r_I * r_I;
      sums.pair_moment[1] += weight * r_I * r_Z;
      sums.pair_moment[2] += weight * r_Z * r_Z;
      sums.pair_count += 1;
      if (!pass.normal_equations) continue;
      const double squared_mahalanobis_cost =
          r_I * (S_cost_inverse(0, 0) * r_I + 2 * S_cost_inverse(0, 1) * r_Z) +
          S_cost_inverse(1, 1) * r_Z * r_Z;
      sums.cost += (nu + 2) * squared_mahalanobis_cost / (nu + squared_mahalanobis_cost);
      // J^T W J and J^T W r with W = weight S^-1 and J = [J_I; J_Z]: u and v are the
      // rows of W J.
      const double W00 = weight * S_inverse(0, 0), W01 = weight * S_inverse(0, 1),
                   W11 = weight * S_inverse(1, 1);
      double u[6], v[6];
      for (int k = 0; k < 6; ++k)
        u[k] = W00 * jacobian_intensity[k] + W01 * jacobian_depth[k],
        v[k] = W01 * jacobian_intensity[k] + W11 * jacobian_depth[k];
      for (int p = 0, k = 0; p < 6; ++p)
        for (int q = p; q < 6; ++q, ++k)
          sums.hessian_upper[k] += jacobian_intensity[p] * u[q] + jacobian_depth[p] * v[q];
      for (int k = 0; k < 6; ++k) sums.gradient[k] += u[k] * r_I + v[k] * r_Z;
    } else {
      const double squared_mahalanobis = r_I * r_I * intensity_scale_inverse;
      const double weight = pass.weighted ? (nu + 1) / (nu + squared_mahalanobis) : 1.0;
      sums.intensity_moment += weight * r_I * r_I;
      sums.intensity_count += 1;
      if (!pass.normal_equations) continue;
      const double squared_mahalanobis_cost = r_I * r_I * cost_intensity_scale_inverse;
      sums.cost += (nu + 1) * squared_mahalanobis_cost / (nu + squared_mahalanobis_cost);
      const double W00 = weight * intensity_scale_inverse;
      for (int p = 0, k = 0; p < 6; ++p) {
        const double W00_J = W00 * jacobian_intensity[p];
        for (int q = p; q < 6; ++q, ++k) sums.hessian_upper[k] += W00_J * jacobian_intensity[q];
        sums.gradient[p] += W00_J * r_I;
      }
    }
  }
  return sums;
}

// The same loop compiled for AVX2 + FMA too, taken where the processor has them and the
// ops' switch allows (MVCNET_OPS_SIMD=0 or cpu::set_simd_enabled(false) force the
// portable loop; Debian builds for plain x86-64): a quarter less time per frame pair.
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2,fma"))) Accumulation accumulate_points_avx2(
    const PassInput& pass, const PassConstants& constants, int64_t begin, int64_t end) {
  return accumulate_points(pass, constants, begin, end);
}
Accumulation accumulate_range(const PassInput& pass, const PassConstants& constants, int64_t begin,
                              int64_t end) {
  return cpu::simd_enabled() ? accumulate_points_avx2(pass, constants, begin, end)
                             : accumulate_points(pass, constants, begin, end);
}
#else
Accumulation accumulate_range(const PassInput& pass, const PassConstants& constants, int64_t begin,
                              int64_t end) {
  return accumulate_points(pass, constants, begin, end);
}
#endif

// One parallel pass: residuals, t weights, normal equations, cost and moments.
// The residuals are never stored: the geometric Jacobian is built at the current warp
// and consumed on the spot.
Accumulation accumulate(const PassInput& pass) {
  const PassConstants constants(pass);
  std::vector<std::pair<int64_t, Accumulation>> parts;
  std::mutex parts_mutex;
  at::parallel_for(0, int64_t(pass.points->size()), kPointsPerTask,
                   [&](int64_t begin, int64_t end) {
                     const Accumulation part = accumulate_range(pass, constants, begin, end);
                     std::lock_guard<std::mutex> lock(parts_mutex);
                     parts.emplace_back(begin, part);
                   });
  // Summed in the order of the points, whichever thread finished first: results do
  // not depend on scheduling.
  std::sort(parts.begin(), parts.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  Accumulation total;
  for (const auto& part : parts) total.add(part.second);
  return total;
}

// The fixed-point step of the scale: the moment weighted under the previous scale.
void update_scale(const Accumulation& sums, Eigen::Matrix2d& scale_matrix) {
  if (sums.pair_count > kMinScalePoints) {
    scale_matrix << sums.pair_moment[0] / sums.pair_count, sums.pair_moment[1] / sums.pair_count,
        sums.pair_moment[1] / sums.pair_count, sums.pair_moment[2] / sums.pair_count;
    scale_matrix += Eigen::Matrix2d::Identity() * kScaleRegularization;
  } else if (sums.intensity_count > kMinScalePoints) {
    scale_matrix(0, 0) = sums.intensity_moment / sums.intensity_count + kScaleRegularization;
  }
}

}  // namespace

const char* to_string(Termination termination) {
  switch (termination) {
    case Termination::kNotTracked:
      return "not tracked";
    case Termination::kTracked:
      return "tracked";
    case Termination::kTooFewReferencePoints:
      return "too few reference pixels with depth";
    case Termination::kDiverged:
      return "diverged (non-finite pose)";
    case Termination::kTooFewResiduals:
      return "too few valid residuals";
    case Termination::kJump:
      return "jump above the bound";
  }
  return "unknown termination";
}

const char* to_string(Objective objective) {
  switch (objective) {
    case Objective::kDvo:
      return "dvo";
    case Objective::kJoint:
      return "joint";
  }
  return "unknown objective";
}

const char* to_string(LevelTermination termination) {
  switch (termination) {
    case LevelTermination::kIncrementBelowPrecision:
      return "increment below the precision";
    case LevelTermination::kMaxIterations:
      return "iteration limit reached";
    case LevelTermination::kCostIncreased:
      return "cost increased (step undone)";
    case LevelTermination::kTooFewResiduals:
      return "too few residuals";
    case LevelTermination::kNonFiniteIncrement:
      return "non-finite increment";
  }
  return "unknown level termination";
}

std::string describe(const OdometryResult& result, const OdometryOptions& options) {
  const std::string text = to_string(result.termination);
  switch (result.termination) {
    case Termination::kTracked:
      return "";
    case Termination::kTooFewReferencePoints:
      return text + " (" + std::to_string(result.reference_points) + ")";
    case Termination::kTooFewResiduals:
      return text + " (" + std::to_string(result.residuals) + " < " +
             std::to_string(options.min_residuals) + ")";
    case Termination::kJump:
      return text + " (" + std::to_string(result.jump_translation) + " m, " +
             std::to_string(result.jump_rotation_deg) + " deg from the initial estimate)";
    default:
      return text;
  }
}

RgbdFrame RgbdFrame::from_bgr(const cv::Mat& bgr, const cv::Mat& depth,
                              const geometry::Pinhole& camera) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("RgbdFrame: 'bgr' must be an 8-bit colour image");
  if (depth.type() != CV_32F)
    throw std::invalid_argument("RgbdFrame: 'depth' must be CV_32F metres");
  if (bgr.size() != depth.size())
    throw std::invalid_argument("RgbdFrame: 'bgr' is " + std::to_string(bgr.cols) + "x" +
                                std::to_string(bgr.rows) + " but 'depth' is " +
                                std::to_string(depth.cols) + "x" + std::to_string(depth.rows));
  if (camera.width != bgr.cols || camera.height != bgr.rows)
    throw std::invalid_argument("RgbdFrame: 'camera' is for " + std::to_string(camera.width) + "x" +
                                std::to_string(camera.height) + " images, the frame is " +
                                std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows));
  camera.validate("RgbdFrame 'camera'");
  RgbdFrame frame;
  frame.camera = camera;
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(frame.intensity, CV_32F, 1.0 / 255.0);
  frame.depth = depth.clone();
  for (int v = 0; v < frame.depth.rows; ++v)
    for (int u = 0; u < frame.depth.cols; ++u) {
      float& z = frame.depth.at<float>(v, u);
      if (!std::isfinite(z) || z < 0) z = 0;  // NaN, inf and negative depth are missing
    }
  return frame;
}

DenseOdometry::DenseOdometry(OdometryOptions options)
    : options_(std::move(options)), cache_(std::make_unique<PyramidCache>()) {
  if (options_.levels < 1 || options_.max_iterations.empty() || options_.subsample.empty() ||
      *std::min_element(options_.subsample.begin(), options_.subsample.end()) < 1 ||
      !(options_.nu > 0) || !(options_.geometric_weight > 0) ||
      !std::isfinite(options_.geometric_weight))
    throw std::invalid_argument(
        "OdometryOptions: levels >= 1, max_iterations and subsample non-empty (subsample >= 1), "
        "nu > 0 and a finite geometric_weight > 0 are required");
}
DenseOdometry::~DenseOdometry() = default;

int DenseOdometry::finest_level(size_t level_count, int width) const {
  int level = options_.finest_level;
  if (level < 0)
    for (level = 0; level + 1 < int(level_count) && (width >> level) > kFinestLevelMaxWidth;)
      ++level;
  return std::min<int>(level, int(level_count) - 1);
}

namespace {
void check_times(const RgbdFrame& frame, const char* which) {
  if (!std::isfinite(frame.time) || !std::isfinite(frame.depth_delay) ||
      std::abs(frame.depth_delay) > kMaxDepthDelay)
    throw std::invalid_argument(std::string("DenseOdometry: the ") + which +
                                " frame's 'time' and 'depth_delay' must be finite seconds, "
                                "the delay within 1 s (got " +
                                std::to_string(frame.time) + ", " +
                                std::to_string(frame.depth_delay) + ")");
}
}  // namespace

void DenseOdometry::set_reference(const RgbdFrame& reference_frame) {
  check_times(reference_frame, "reference");
  if (!reference_) reference_ = std::make_unique<ReferenceFrame>();
  auto& reference = *reference_;
  const auto levels = cache_->holds(reference_frame)
                          ? cache_->pyramid
                          : pyramid(reference_frame, options_.levels, options_.min_level_size);
  reference.levels.resize(levels.size());  // buffers of the previous reference are reused
  const int finest = finest_level(levels.size(), levels[0].intensity.cols);
  for (size_t level = 0; level < levels.size(); ++level) {
    const Image& image = levels[level];
    auto& reference_level = reference.levels[level];
    reference_level.camera = image.camera;
    reference_level.intensity = image.intensity;
    reference_level.depth_points.clear();
    reference_level.pixels.clear();
    reference_level.smooth_depth.clear();
    reference_level.depth_normals.clear();
    const double fx = image.camera.fx, fy = image.camera.fy, cx = image.camera.cx,
                 cy = image.camera.cy;
    const auto& subsample = options_.subsample;
    // One pixel in `step`; levels finer than the finest used get no points.
    const int step =
        int(level) < finest ? 1 : subsample[std::min<size_t>(level - finest, subsample.size() - 1)];
    for (int v = 1; v + 1 < image.intensity.rows && int(level) >= finest; ++v) {
      const float *depth_row = image.depth.ptr<float>(v),
                  *depth_row_above = image.depth.ptr<float>(v - 1),
                  *depth_row_below = image.depth.ptr<float>(v + 1);
      for (int u = 1; u + 1 < image.intensity.cols; ++u) {
        if (step > 1 && (u + v * ((step + 1) / 2)) % step) continue;
        const double Z = depth_row[u];
        if (!(Z >= options_.min_depth && Z <= options_.max_depth)) continue;
        reference_level.depth_points.emplace_back((u - cx) / fx * Z, (v - cy) / fy * Z, Z);
        reference_level.pixels.emplace_back(u, v);
        const float depth_left = depth_row[u - 1], depth_right = depth_row[u + 1],
                    depth_up = depth_row_above[u], depth_down = depth_row_below[u];
        const bool smooth = depth_left > 0 && depth_right > 0 && depth_up > 0 && depth_down > 0 &&
                            std::abs(depth_right - depth_left) < kSmoothDepthStepRatio * Z &&
                            std::abs(depth_down - depth_up) < kSmoothDepthStepRatio * Z;
        // The normal from the four neighbours' points, (right - left) x (down - up),
        // turned to face the camera.
        Eigen::Vector3f normal = Eigen::Vector3f::Zero();
        if (smooth) {
          auto point = [&](int column, int row, float z) {
            return Eigen::Vector3f(float((column - cx) / fx) * z, float((row - cy) / fy) * z, z);
          };
          normal = (point(u + 1, v, depth_right) - point(u - 1, v, depth_left))
                       .cross(point(u, v + 1, depth_down) - point(u, v - 1, depth_up));
          const float length = normal.norm();
          normal = length > 0 ? Eigen::Vector3f(normal / length) : Eigen::Vector3f::Zero();
          if (normal.dot(reference_level.depth_points.back().cast<float>()) > 0) normal = -normal;
        }
        reference_level.depth_normals.push_back(normal);
        // No geometric residual where the point-to-plane one has no normal.
        const bool has_normal = normal.squaredNorm() > 0 || options_.objective != Objective::kJoint;
        reference_level.smooth_depth.push_back(smooth && has_normal && options_.use_depth);
      }
    }
    reference_level.place(geometry::Pose::Identity(), true);
    if (int(level) == finest)
      reference.points_with_depth = int(reference_level.depth_points.size());
  }
  reference_time_ = reference_frame.time;
  reference_delay_ = reference_frame.depth_delay;
}

OdometryResult DenseOdometry::track(const RgbdFrame& current, const geometry::Pose& initial) {
  if (!reference_) throw std::logic_error("DenseOdometry::track: call set_reference first");
  check_times(current, "current");
  const auto& reference_full = reference_->levels.front();  // at the input resolution
  if (current.camera.width != reference_full.camera.width ||
      current.camera.height != reference_full.camera.height)
    throw std::invalid_argument("DenseOdometry::track: the current frame is " +
                                std::to_string(current.camera.width) + "x" +
                                std::to_string(current.camera.height) + ", the reference " +
                                std::to_string(reference_full.camera.width) + "x" +
                                std::to_string(reference_full.camera.height));
  OdometryResult result;
  result.reference_points = reference_->points_with_depth;
  if (reference_->points_with_depth < options_.min_residuals) {
    result.termination = Termination::kTooFewReferencePoints;
    return result;
  }
  if (!cache_->holds(current))
    *cache_ = {current.intensity, current.depth,
               pyramid(current, int(reference_->levels.size()), options_.min_level_size)};
  const auto& current_pyramid = cache_->pyramid;
  geometry::Pose T_cur_ref = initial;
  Mat6 information_finest = Mat6::Zero();
  int residuals_finest = 0;
  double error_finest = 0;

  const double frame_interval = current.time - reference_time_;
  const bool compensate_delay = options_.compensate_depth_delay && frame_interval != 0 &&
                                std::abs(frame_interval) <= options_.max_delay_interval &&
                                (reference_delay_ != 0 || current.depth_delay != 0);
  const int finest =
      finest_level(reference_->levels.size(), int(reference_->levels[0].camera.width));
  PassInput pass;
  pass.nu = options_.nu;
  pass.occlusion_ratio = options_.occlusion_ratio;
  pass.point_to_plane = options_.objective == Objective::kJoint;
  pass.geometric_weight = options_.geometric_weight;
  pass.scale_matrix = Eigen::Matrix2d::Identity() * kInitialScaleVariance;
  bool scale_started = false;
  for (int level = int(reference_->levels.size()) - 1; level >= finest; --level) {
    auto& reference_level = reference_->levels[level];
    // The reference depth, taken reference_delay_ after its colour image, moved back to
    // the colour instant: T(a)^-1 with T(a) the motion over the fraction a of the pair.
    if (compensate_delay && reference_delay_ != 0)
      reference_level.place(
          geometry::fraction_of(T_cur_ref, reference_delay_ / frame_interval).inverse(), false);
    else if (!reference_level.placed_in_sync)
      reference_level.place(geometry::Pose::Identity(), true);
    pass.points = &reference_level.points;
    pass.current = &current_pyramid[level];
    // The current depth is seen current.depth_delay after its colour image: points in the
    // current colour camera are moved by T(1 + a) T^-1 = T(a) before the depth lookup.
    auto set_pose = [&](const geometry::Pose& pose) {
      pass.T_cur_ref = pose;
      pass.depth_delayed = compensate_delay && current.depth_delay != 0;
      pass.T_depth_color = pass.depth_delayed
                               ? geometry::fraction_of(pose, current.depth_delay / frame_interval)
                               : geometry::Pose::Identity();
    };
    set_pose(T_cur_ref);
    if (!scale_started) {  // the first scale: the plain moment, then fixed-point steps
      pass.weighted = pass.normal_equations = false;
      update_scale(accumulate(pass), pass.scale_matrix);
      pass.weighted = true;
      for (int step = 0; step < kInitialScaleSteps; ++step)
        update_scale(accumulate(pass), pass.scale_matrix);
      scale_started = true;
    }
    pass.weighted = pass.normal_equations = true;
    // The step test compares costs under one scale per level.
    pass.cost_scale_matrix = pass.scale_matrix;
    const auto& iteration_limits = options_.max_iterations;
    const int max_iterations =
        iteration_limits[std::min<size_t>(level - finest, iteration_limits.size() - 1)];
    LevelStats stats;
    stats.level = level;
    stats.termination = LevelTermination::kMaxIterations;  // unless the loop stops earlier
    double previous_cost = std::numeric_limits<double>::infinity();
    geometry::Pose T_before_step = T_cur_ref;
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      set_pose(T_cur_ref);
      const Accumulation sums = accumulate(pass);
      if (sums.valid_residuals < kMinResidualsPerStep) {
        stats.termination = LevelTermination::kTooFewResiduals;
        break;
      }
      const double cost = sums.cost / sums.valid_residuals;
      if (iteration > 0 && cost > previous_cost) {  // the last step made it worse: undo it
        T_cur_ref = T_before_step;
        stats.termination = LevelTermination::kCostIncreased;
        break;
      }
      update_scale(sums, pass.scale_matrix);  // re-estimated every iteration, used by the next
      previous_cost = cost;
      ++result.iterations;
      ++stats.iterations;
      stats.error = cost;
      stats.residuals = sums.valid_residuals;
      const Mat6 hessian = sums.hessian();
      if (level == finest) {
        information_finest = hessian;
        residuals_finest = sums.valid_residuals;
        error_finest = cost;
      }
      const Vec6 xi = hessian.ldlt().solve(Eigen::Map<const Vec6>(sums.gradient));
      if (!xi.allFinite()) {
        stats.termination = LevelTermination::kNonFiniteIncrement;
        break;
      }
      T_before_step = T_cur_ref;
      T_cur_ref = T_cur_ref * se3_exp(xi).inverse();
      if (xi.norm() < options_.precision) {
        stats.termination = LevelTermination::kIncrementBelowPrecision;
        break;
      }
    }
    result.levels.push_back(stats);
  }
  result.T_cur_ref = T_cur_ref;
  result.information = information_finest;
  result.residuals = residuals_finest;
  result.valid_ratio =
      reference_->points_with_depth ? double(residuals_finest) / reference_->points_with_depth : 0;
  result.error = error_finest;
  // How far the alignment moved from its start.
  const geometry::Pose T_jump = T_cur_ref * initial.inverse();
  result.jump_translation = T_jump.translation().norm();
  result.jump_rotation_deg = Eigen::AngleAxisd(T_jump.rotation()).angle() * 180 / M_PI;
  if (!T_cur_ref.matrix().allFinite())
    result.termination = Termination::kDiverged;
  else if (residuals_finest < options_.min_residuals)
    result.termination = Termination::kTooFewResiduals;
  else if (result.jump_translation > options_.max_translation ||
           result.jump_rotation_deg > options_.max_rotation_deg)
    result.termination = Termination::kJump;
  else
    result.termination = Termination::kTracked;
  result.success = result.termination == Termination::kTracked;
  return result;
}

}  // namespace mvcnet::pose
