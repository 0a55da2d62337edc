#include "mvcnet/pose/dense_odometry.h"

#include <ATen/Parallel.h>
#include <opencv2/imgproc.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>

namespace mvcnet::pose {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// SE(3) exponential of a twist (v, w).
geometry::Pose se3_exp(const Vec6& xi) {
  const Eigen::Vector3d v = xi.head<3>(), w = xi.tail<3>();
  const double theta = w.norm();
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity(), V = Eigen::Matrix3d::Identity();
  if (theta > 1e-10) {
    const double a = std::sin(theta) / theta, b = (1 - std::cos(theta)) / (theta * theta),
                 c = (theta - std::sin(theta)) / (theta * theta * theta);
    R += a * W + b * W * W;
    V += b * W + c * W * W;
  } else {
    R += W;
    V += 0.5 * W;
  }
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() = R;
  T.translation() = V * v;
  return T;
}

struct Image {
  cv::Mat I, Z;  // CV_32F
  geometry::Pinhole cam;
};

// 2x2 mean for intensity; depth averaged over the block's valid values when they agree
// (within 5%), else the nearest one, so no surface is invented across an edge.
Image downsample(const Image& in) {
  Image out;
  const int W = (in.I.cols + 1) / 2, H = (in.I.rows + 1) / 2;
  out.cam = in.cam.resized(W, H);
  out.I.create(H, W, CV_32F);
  out.Z.create(H, W, CV_32F);
  at::parallel_for(0, H, 16, [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y) {
      const int ya = int(2 * y), yb = std::min(ya + 1, in.I.rows - 1);
      const float *ia = in.I.ptr<float>(ya), *ib = in.I.ptr<float>(yb);
      const float *za = in.Z.ptr<float>(ya), *zb = in.Z.ptr<float>(yb);
      float *io = out.I.ptr<float>(int(y)), *zo = out.Z.ptr<float>(int(y));
      for (int x = 0; x < W; ++x) {
        const int xa = 2 * x, xb = std::min(xa + 1, in.I.cols - 1);
        io[x] = 0.25f * (ia[xa] + ia[xb] + ib[xa] + ib[xb]);
        float zsum = 0, zmin = 1e30f, zmax = 0;
        int count = 0;
        for (const float z : {za[xa], za[xb], zb[xa], zb[xb]})
          if (z > 0) zsum += z, zmin = std::min(zmin, z), zmax = std::max(zmax, z), ++count;
        zo[x] = count == 0 ? 0.0f : (zmax - zmin < 0.05f * zmin ? zsum / count : zmin);
      }
    }
  });
  return out;
}

std::vector<Image> pyramid(const RgbdFrame& f, int levels, int min_size) {
  std::vector<Image> p{{f.intensity, f.depth, f.camera}};
  while (int(p.size()) < levels && std::min(p.back().I.cols, p.back().I.rows) / 2 >= min_size)
    p.push_back(downsample(p.back()));
  return p;
}

inline bool bilinear(const cv::Mat& m, double x, double y, float& out) {
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= m.cols || y0 + 1 >= m.rows) return false;
  const float a = float(x - x0), b = float(y - y0);
  const float* r0 = m.ptr<float>(y0) + x0;
  const float* r1 = m.ptr<float>(y0 + 1) + x0;
  out = (1 - b) * ((1 - a) * r0[0] + a * r0[1]) + b * ((1 - a) * r1[0] + a * r1[1]);
  return true;
}

// Bilinear depth and its gradient (d/dx, d/dy) where the 2x2 footprint is a smooth surface.
inline bool bilinear_depth(const cv::Mat& m, double x, double y, float& z, float& dzdx,
                           float& dzdy) {
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= m.cols || y0 + 1 >= m.rows) return false;
  const float a = float(x - x0), b = float(y - y0);
  const float* r0 = m.ptr<float>(y0) + x0;
  const float* r1 = m.ptr<float>(y0 + 1) + x0;
  const float lo = std::min(std::min(r0[0], r0[1]), std::min(r1[0], r1[1]));
  const float hi = std::max(std::max(r0[0], r0[1]), std::max(r1[0], r1[1]));
  if (!(lo > 0) || hi - lo > 0.05f * lo) return false;
  z = (1 - b) * ((1 - a) * r0[0] + a * r0[1]) + b * ((1 - a) * r1[0] + a * r1[1]);
  dzdx = (1 - b) * (r0[1] - r0[0]) + b * (r1[1] - r1[0]);
  dzdy = (1 - a) * (r1[0] - r0[0]) + a * (r1[1] - r0[1]);
  return true;
}

}  // namespace

// Per level: reference points and their (photometric, geometric) Jacobians at the
// reference, plus scratch space for residuals, all allocated once.
class ReferenceFrame {
 public:
  struct Level {
    geometry::Pinhole cam;
    std::vector<Eigen::Vector3d> P;
    std::vector<Vec6> JI, JZ;
    std::vector<float> Iref;
    std::vector<uint8_t> has_jz;
    // scratch of the current iteration
    std::vector<Eigen::Vector2d> r;
    std::vector<uint8_t> state;  // 0 invalid, 1 photometric only, 2 both
  };
  std::vector<Level> levels;
  int points_with_depth = 0;
};

struct PyramidCache {
  cv::Mat I, Z;  // holding the buffers keeps their addresses from being reused
  std::vector<Image> pyramid;
  bool holds(const RgbdFrame& f) const {
    return !pyramid.empty() && f.intensity.data == I.data && f.depth.data == Z.data &&
           f.intensity.size() == I.size() && f.depth.size() == Z.size();
  }
};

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
  RgbdFrame f;
  f.camera = camera;
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(f.intensity, CV_32F, 1.0 / 255.0);
  f.depth = depth.clone();
  int valid = 0;
  for (int v = 0; v < f.depth.rows; ++v)
    for (int u = 0; u < f.depth.cols; ++u) {
      float& z = f.depth.at<float>(v, u);
      if (!std::isfinite(z) || z < 0) z = 0;  // NaN, inf and negative depth are missing
      valid += z > 0;
    }
  if (valid == 0) throw std::invalid_argument("RgbdFrame: 'depth' has no valid pixel");
  return f;
}

DenseOdometry::DenseOdometry(OdometryOptions options)
    : options_(std::move(options)), cache_(std::make_unique<PyramidCache>()) {
  if (options_.levels < 1 || options_.max_iterations.empty() || !(options_.nu > 0))
    throw std::invalid_argument(
        "OdometryOptions: levels >= 1, max_iterations non-empty and nu > 0 are required");
}
DenseOdometry::~DenseOdometry() = default;

int DenseOdometry::finest_level(size_t levels, int width) const {
  int l = options_.finest_level;
  if (l < 0)
    for (l = 0; l + 1 < int(levels) && (width >> l) > 320;) ++l;
  return std::min<int>(l, int(levels) - 1);
}

void DenseOdometry::set_reference(const RgbdFrame& ref) {
  auto r = std::make_unique<ReferenceFrame>();
  const auto pyr =
      cache_->holds(ref) ? cache_->pyramid : pyramid(ref, options_.levels, options_.min_level_size);
  for (size_t l = 0; l < pyr.size(); ++l) {
    const Image& im = pyr[l];
    ReferenceFrame::Level L;
    L.cam = im.cam;
    const double fx = im.cam.fx, fy = im.cam.fy, cx = im.cam.cx, cy = im.cam.cy;
    const int finest = finest_level(pyr.size(), pyr[0].I.cols);
    const int sub = options_.finest_subsample;
    for (int v = 1; v + 1 < im.I.rows && int(l) >= finest; ++v)
      for (int u = 1; u + 1 < im.I.cols; ++u) {
        if (int(l) == finest && (u + v * ((sub + 1) / 2)) % sub) continue;
        const double Z = im.Z.at<float>(v, u);
        if (!(Z >= options_.min_depth && Z <= options_.max_depth)) continue;
        const Eigen::Vector3d P((u - cx) / fx * Z, (v - cy) / fy * Z, Z);
        const double gx = 0.5 * (im.I.at<float>(v, u + 1) - im.I.at<float>(v, u - 1));
        const double gy = 0.5 * (im.I.at<float>(v + 1, u) - im.I.at<float>(v - 1, u));
        Eigen::Matrix<double, 2, 3> Jpi;
        Jpi << fx / Z, 0, -fx * P.x() / (Z * Z), 0, fy / Z, -fy * P.y() / (Z * Z);
        Eigen::Matrix<double, 3, 6> Jp;
        Jp << 1, 0, 0, 0, P.z(), -P.y(), 0, 1, 0, -P.z(), 0, P.x(), 0, 0, 1, P.y(), -P.x(), 0;
        const Eigen::Matrix<double, 2, 6> JpiJp = Jpi * Jp;
        L.P.push_back(P);
        L.Iref.push_back(im.I.at<float>(v, u));
        L.JI.push_back((gx * JpiJp.row(0) + gy * JpiJp.row(1)).transpose());
        const float zl = im.Z.at<float>(v, u - 1), zr = im.Z.at<float>(v, u + 1);
        const float zu = im.Z.at<float>(v - 1, u), zd = im.Z.at<float>(v + 1, u);
        const bool smooth = zl > 0 && zr > 0 && zu > 0 && zd > 0 && std::abs(zr - zl) < 0.1 * Z &&
                            std::abs(zd - zu) < 0.1 * Z;
        L.JZ.push_back(Vec6::Zero());  // computed at the current warp (see track)
        L.has_jz.push_back(smooth && options_.use_depth);
      }
    L.r.resize(L.P.size());
    L.state.resize(L.P.size());
    if (int(l) == finest) r->points_with_depth = int(L.P.size());
    r->levels.push_back(std::move(L));
  }
  reference_ = std::move(r);
}

OdometryResult DenseOdometry::track(const RgbdFrame& cur, const geometry::Pose& initial) {
  if (!reference_) throw std::logic_error("DenseOdometry::track: call set_reference first");
  const auto& ref0 = reference_->levels.front();
  if (cur.camera.width != ref0.cam.width || cur.camera.height != ref0.cam.height)
    throw std::invalid_argument(
        "DenseOdometry::track: the current frame is " + std::to_string(cur.camera.width) + "x" +
        std::to_string(cur.camera.height) + ", the reference " + std::to_string(ref0.cam.width) +
        "x" + std::to_string(ref0.cam.height));
  OdometryResult result;
  if (reference_->points_with_depth < options_.min_residuals) {
    result.reason = "too few reference pixels with depth (" +
                    std::to_string(reference_->points_with_depth) + ")";
    return result;
  }
  if (!cache_->holds(cur))
    *cache_ = {cur.intensity, cur.depth,
               pyramid(cur, int(reference_->levels.size()), options_.min_level_size)};
  const auto& pyr = cache_->pyramid;
  geometry::Pose T = initial;
  const double nu = options_.nu;
  Eigen::Matrix2d S = Eigen::Matrix2d::Identity() * 1e-2;
  Mat6 H_final = Mat6::Zero();
  int final_count = 0;
  double final_error = 0;

  const int finest = finest_level(reference_->levels.size(), int(reference_->levels[0].cam.width));
  for (int l = int(reference_->levels.size()) - 1; l >= finest; --l) {
    auto& L = reference_->levels[l];
    const Image& im = pyr[l];
    const int n = int(L.P.size());
    const int max_it =
        options_.max_iterations[std::min<size_t>(l - finest, options_.max_iterations.size() - 1)];
    double prev_cost = std::numeric_limits<double>::infinity();
    geometry::Pose T_prev = T;
    bool first_in_level = true;
    Eigen::Matrix2d S_cost = S;  // the step test compares costs under one scale per level
    for (int it = 0; it < max_it; ++it) {
      // Residuals at T.
      const Eigen::Matrix3d Rd = T.rotation();
      const Eigen::Matrix3f R = Rd.cast<float>();
      const Eigen::Vector3f t = T.translation().cast<float>();
      const double fx = im.cam.fx, fy = im.cam.fy, cx = im.cam.cx, cy = im.cam.cy;
      std::atomic<int> count{0};
      at::parallel_for(0, n, 2048, [&](int64_t b, int64_t e) {
        int local = 0;
        for (int64_t i = b; i < e; ++i) {
          const Eigen::Vector3f Pf = R * L.P[i].cast<float>() + t;
          L.state[i] = 0;
          if (Pf.z() <= 0) continue;
          const double x = fx * Pf.x() / Pf.z() + cx, y = fy * Pf.y() / Pf.z() + cy;
          float Ic;
          if (!bilinear(im.I, x, y, Ic)) continue;
          L.r[i].x() = Ic - L.Iref[i];
          L.r[i].y() = 0;
          L.state[i] = 1;
          float Zc, dzx, dzy;
          if (L.has_jz[i] && bilinear_depth(im.Z, x, y, Zc, dzx, dzy)) {
            if (Zc < (1 - options_.occlusion_ratio) * Pf.z()) {  // something nearer hides the point
              L.state[i] = 0;
              continue;
            }
            L.r[i].y() = Zc - Pf.z();
            L.state[i] = 2;
            // The geometric residual's Jacobian at the current warp, for the same
            // reference-side increment: d P' / d xi = -R [I | -[P]x].
            const double iz = 1.0 / Pf.z();
            const Eigen::RowVector3d dr(dzx * fx * iz, dzy * fy * iz,
                                        -(dzx * fx * Pf.x() + dzy * fy * Pf.y()) * iz * iz - 1.0);
            const Eigen::RowVector3d a = dr * Rd;
            const Eigen::Vector3d& P = L.P[i];
            L.JZ[i] << a(0), a(1), a(2), a(2) * P.y() - a(1) * P.z(), a(0) * P.z() - a(2) * P.x(),
                a(1) * P.x() - a(0) * P.y();
          }
          ++local;
        }
        count += local;
      });
      // Scale matrix of the bivariate t-distribution, re-estimated by a few fixed-point steps.
      auto weight = [&](const Eigen::Vector2d& r, uint8_t st, const Eigen::Matrix2d& Sinv) {
        const double m = st == 2 ? r.dot(Sinv * r) : r.x() * r.x() / S(0, 0);
        return (nu + (st == 2 ? 2 : 1)) / (nu + m);
      };
      // Second moment of the two-dimensional residuals, weighted by the current t weights
      // (or not), as one parallel reduction.
      auto moment = [&](bool weighted, const Eigen::Matrix2d& Sinv) {
        Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
        double m = 0;
        std::mutex mu;
        at::parallel_for(0, n, 8192, [&](int64_t b, int64_t e) {
          Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
          double k = 0;
          for (int64_t i = b; i < e; ++i)
            if (L.state[i] == 2) {
              const double w = weighted ? weight(L.r[i], 2, Sinv) : 1.0;
              c += w * L.r[i] * L.r[i].transpose();
              k += 1;
            }
          std::lock_guard<std::mutex> lock(mu);
          C += c;
          m += k;
        });
        return std::make_pair(C, m);
      };
      if (first_in_level) {
        const auto [C, m] = moment(false, Eigen::Matrix2d::Identity());
        if (m > 10) S = C / m + Eigen::Matrix2d::Identity() * 1e-8;
      }
      for (int k = 0; k < 3; ++k) {
        const auto [C, m] = moment(true, S.inverse());
        if (m > 10) S = C / m + Eigen::Matrix2d::Identity() * 1e-10;
      }
      if (first_in_level) S_cost = S;
      const Eigen::Matrix2d Sinv = S.inverse(), Sc_inv = S_cost.inverse();
      // Normal equations and the robust cost.
      Mat6 H = Mat6::Zero();
      Vec6 g = Vec6::Zero();
      double cost = 0;
      std::mutex mu;
      at::parallel_for(0, n, 4096, [&](int64_t b, int64_t e) {
        Mat6 h = Mat6::Zero();
        Vec6 gg = Vec6::Zero();
        double c = 0;
        for (int64_t i = b; i < e; ++i) {
          const uint8_t st = L.state[i];
          if (!st) continue;
          const Eigen::Vector2d& r = L.r[i];
          const double w = weight(r, st, Sinv);
          if (st == 2) {
            Eigen::Matrix<double, 2, 6> J;
            J.row(0) = L.JI[i].transpose();
            J.row(1) = L.JZ[i].transpose();
            const Eigen::Matrix<double, 6, 2> JtW = J.transpose() * (w * Sinv);
            h.noalias() += JtW * J;
            gg.noalias() += JtW * r;
            c += w * r.dot(Sc_inv * r);
          } else {
            const double s = w / S(0, 0);
            h.noalias() += s * L.JI[i] * L.JI[i].transpose();
            gg.noalias() += s * L.JI[i] * r.x();
            c += w * r.x() * r.x() / S_cost(0, 0);
          }
        }
        std::lock_guard<std::mutex> lock(mu);
        H += h;
        g += gg;
        cost += c;
      });
      const int valid = count.load();
      if (valid < 6) break;
      cost /= valid;
      if (!first_in_level && cost > prev_cost) {  // the last step made it worse: undo, next level
        T = T_prev;
        break;
      }
      first_in_level = false;
      prev_cost = cost;
      ++result.iterations;
      if (l == finest) H_final = H, final_count = valid, final_error = cost;
      const Vec6 xi = H.ldlt().solve(g);
      if (!xi.allFinite()) break;
      T_prev = T;
      T = T * se3_exp(xi).inverse();
      if (xi.norm() < options_.precision) break;
    }
  }
  result.T_cur_ref = T;
  result.information = H_final;
  result.residuals = final_count;
  result.valid_ratio =
      reference_->points_with_depth ? double(final_count) / reference_->points_with_depth : 0;
  result.error = final_error;
  const geometry::Pose jump = T * initial.inverse();  // how far the alignment moved from its start
  const double jump_deg = Eigen::AngleAxisd(jump.rotation()).angle() * 180 / M_PI;
  if (!T.matrix().allFinite()) {
    result.reason = "diverged (non-finite pose)";
  } else if (final_count < options_.min_residuals) {
    result.reason = "too few valid residuals (" + std::to_string(final_count) + " < " +
                    std::to_string(options_.min_residuals) + ")";
  } else if (jump.translation().norm() > options_.max_translation ||
             jump_deg > options_.max_rotation_deg) {
    result.reason = "jump above the bound (" + std::to_string(jump.translation().norm()) + " m, " +
                    std::to_string(jump_deg) + " deg from the initial estimate)";
  } else {
    result.success = true;
  }
  return result;
}

}  // namespace mvcnet::pose
