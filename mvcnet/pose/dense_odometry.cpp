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

// The fraction a of the motion T along a constant velocity, to first order in the
// translation's coupling with the rotation (a moves by milliseconds here).
geometry::Pose fraction_of(const geometry::Pose& T, double a) {
  const Eigen::AngleAxisd r(T.rotation());
  geometry::Pose F = geometry::Pose::Identity();
  F.linear() = Eigen::AngleAxisd(a * r.angle(), r.axis()).toRotationMatrix();
  F.translation() = a * T.translation();
  return F;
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

// Per level: the reference's points and their photometric terms (intensity and its
// Jacobian, for the inverse compositional step), allocated once and reused.
struct PointTerms {
  float X, Y, Z;  // in the reference colour camera
  float intensity;
  float JI[6];     // d intensity residual / d xi at the reference
  uint8_t usable;  // projects inside the reference image
  uint8_t depth;   // has a smooth depth neighbourhood: geometric residual used
};

class ReferenceFrame {
 public:
  struct Level {
    geometry::Pinhole cam;
    cv::Mat I;                               // reference intensity at this level
    std::vector<Eigen::Vector3d> Pd;         // back-projected depth pixels (depth camera)
    std::vector<std::pair<int, int>> pixel;  // their (u, v)
    std::vector<uint8_t> smooth;
    std::vector<PointTerms> points;
    bool placed_in_sync = false;  // points == Pd, photometric terms at the pixels
    // Moves the points by T_color_depth and samples the reference intensity and its
    // gradient where they project: the reference side of the photometric residual.
    void place(const geometry::Pose& T_color_depth, bool in_sync);
  };
  std::vector<Level> levels;
  int points_with_depth = 0;
};

void ReferenceFrame::Level::place(const geometry::Pose& C, bool in_sync) {
  const double fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
  points.resize(Pd.size());
  at::parallel_for(0, int64_t(Pd.size()), 2048, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      PointTerms& q = points[i];
      const Eigen::Vector3d p = in_sync ? Pd[i] : Eigen::Vector3d(C * Pd[i]);
      const double Z = p.z();
      float i0, il, ir, iu, id;
      if (in_sync) {  // at the pixel itself
        const auto [u, v] = pixel[i];
        i0 = I.at<float>(v, u), il = I.at<float>(v, u - 1), ir = I.at<float>(v, u + 1);
        iu = I.at<float>(v - 1, u), id = I.at<float>(v + 1, u);
        q.usable = 1;
      } else {
        const double x = fx * p.x() / Z + cx, y = fy * p.y() / Z + cy;
        q.usable = Z > 0 && bilinear(I, x, y, i0) && bilinear(I, x - 1, y, il) &&
                   bilinear(I, x + 1, y, ir) && bilinear(I, x, y - 1, iu) &&
                   bilinear(I, x, y + 1, id);
        if (!q.usable) continue;
      }
      const double gx = 0.5 * (ir - il), gy = 0.5 * (id - iu);
      // Photometric Jacobian: gradient x projection Jacobian x d(exp(xi) P)/d xi.
      const double iz = 1.0 / Z, gxf = gx * fx * iz, gyf = gy * fy * iz;
      const double gz = -(gxf * p.x() + gyf * p.y()) * iz;
      const Eigen::Vector3d a(gxf, gyf, gz);  // d I / d P
      q.X = float(p.x()), q.Y = float(p.y()), q.Z = float(Z);
      q.intensity = i0;
      q.JI[0] = float(a.x()), q.JI[1] = float(a.y()), q.JI[2] = float(a.z());
      q.JI[3] = float(a.z() * p.y() - a.y() * p.z());
      q.JI[4] = float(a.x() * p.z() - a.z() * p.x());
      q.JI[5] = float(a.y() * p.x() - a.x() * p.y());
      q.depth = smooth[i];
    }
  });
  placed_in_sync = in_sync;
}

struct PyramidCache {
  cv::Mat I, Z;  // holding the buffers keeps their addresses from being reused
  std::vector<Image> pyramid;
  bool holds(const RgbdFrame& f) const {
    return !pyramid.empty() && f.intensity.data == I.data && f.depth.data == Z.data &&
           f.intensity.size() == I.size() && f.depth.size() == Z.size();
  }
};

namespace {

// What one pass over a level's points gathers at the current pose: the normal
// equations, the robust cost, and the second moments the t-distribution's scale is
// re-estimated from.
struct Accumulation {
  double H[21] = {};  // upper triangle, row by row
  double g[6] = {};
  double cost = 0;
  double C2[3] = {}, m2 = 0;  // weighted moment (xx, xy, yy) of two-residual points
  double c1 = 0, m1 = 0;      // ... of intensity-only points
  int valid = 0;
  void add(const Accumulation& o) {
    for (int k = 0; k < 21; ++k) H[k] += o.H[k];
    for (int k = 0; k < 6; ++k) g[k] += o.g[k];
    cost += o.cost, C2[0] += o.C2[0], C2[1] += o.C2[1], C2[2] += o.C2[2], m2 += o.m2;
    c1 += o.c1, m1 += o.m1, valid += o.valid;
  }
  Mat6 hessian() const {
    Mat6 h;
    for (int p = 0, k = 0; p < 6; ++p)
      for (int q = p; q < 6; ++q, ++k) h(p, q) = h(q, p) = H[k];
    return h;
  }
};

struct PassInput {
  const std::vector<PointTerms>* points;
  const Image* current;
  geometry::Pose T, C;  // reference -> current colour camera; current colour -> depth camera
  bool delay;           // C differs from the identity
  Eigen::Matrix2d S;    // scale of the t-distribution for the weights
  Eigen::Matrix2d S_cost;
  double nu, occlusion_ratio;
  bool weighted, normal_equations;  // false, false: a plain moment, to start the scale
};

struct PassConstants {
  Eigen::Matrix3f R, Rc, RcR;
  Eigen::Vector3f t, tc;
  float fx, fy, cx, cy, near;
  Eigen::Matrix2d Si, Sci;
  double nu, s00, sc00;
  explicit PassConstants(const PassInput& in)
      : R(in.T.rotation().cast<float>()),
        Rc(in.C.rotation().cast<float>()),
        RcR(Rc * R),
        t(in.T.translation().cast<float>()),
        tc(in.C.translation().cast<float>()),
        fx(float(in.current->cam.fx)),
        fy(float(in.current->cam.fy)),
        cx(float(in.current->cam.cx)),
        cy(float(in.current->cam.cy)),
        near(float(1 - in.occlusion_ratio)),
        Si(in.S.inverse()),
        Sci(in.S_cost.inverse()),
        nu(in.nu),
        s00(1.0 / in.S(0, 0)),
        sc00(1.0 / in.S_cost(0, 0)) {}
};

// Points [b, e) of a pass.
__attribute__((always_inline)) inline Accumulation accumulate_points(const PassInput& in,
                                                                     const PassConstants& k,
                                                                     int64_t b, int64_t e) {
  const auto& pts = *in.points;
  const Image& im = *in.current;
  const auto &R = k.R, &Rc = k.Rc, &RcR = k.RcR;
  const auto &t = k.t, &tc = k.tc;
  const float fx = k.fx, fy = k.fy, cx = k.cx, cy = k.cy, near = k.near;
  const auto &Si = k.Si, &Sci = k.Sci;
  const double nu = k.nu, s00 = k.s00, sc00 = k.sc00;
  Accumulation acc;
  for (int64_t i = b; i < e; ++i) {
    const PointTerms& q = pts[i];
    if (!q.usable) continue;
    const Eigen::Vector3f P(q.X, q.Y, q.Z);
    const Eigen::Vector3f Pf = R * P + t;
    if (Pf.z() <= 0) continue;
    const float iz = 1.0f / Pf.z();
    const double x = fx * Pf.x() * iz + cx, y = fy * Pf.y() * iz + cy;
    float Ic;
    if (!bilinear(im.I, x, y, Ic)) continue;
    const double r0 = Ic - q.intensity;
    double r1 = 0, JZ[6];
    bool two = false;
    if (q.depth) {
      const Eigen::Vector3f Pz = in.delay ? Eigen::Vector3f(Rc * Pf + tc) : Pf;
      const float izz = in.delay ? 1.0f / Pz.z() : iz;
      const double xz = in.delay ? fx * Pz.x() * izz + cx : x;
      const double yz = in.delay ? fy * Pz.y() * izz + cy : y;
      float Zc, dzx, dzy;
      if (Pz.z() > 0 && bilinear_depth(im.Z, xz, yz, Zc, dzx, dzy)) {
        if (Zc < near * Pz.z()) continue;  // something nearer hides the point
        r1 = Zc - Pz.z();
        two = true;
        // d r1 / d xi for the reference-side increment: dr/dP' (-Rc R) [I | -[P]x],
        // with Rc held fixed.
        const Eigen::RowVector3f dr(dzx * fx * izz, dzy * fy * izz,
                                    -(dzx * fx * Pz.x() + dzy * fy * Pz.y()) * izz * izz - 1);
        const Eigen::RowVector3f a = dr * RcR;
        JZ[0] = a(0), JZ[1] = a(1), JZ[2] = a(2);
        JZ[3] = a(2) * P.y() - a(1) * P.z();
        JZ[4] = a(0) * P.z() - a(2) * P.x();
        JZ[5] = a(1) * P.x() - a(0) * P.y();
      }
    }
    ++acc.valid;
    const float* JI = q.JI;
    if (two) {
      const double m = r0 * (Si(0, 0) * r0 + 2 * Si(0, 1) * r1) + Si(1, 1) * r1 * r1;
      const double w = in.weighted ? (nu + 2) / (nu + m) : 1.0;
      acc.C2[0] += w * r0 * r0, acc.C2[1] += w * r0 * r1, acc.C2[2] += w * r1 * r1;
      acc.m2 += 1;
      if (!in.normal_equations) continue;
      const double mc = r0 * (Sci(0, 0) * r0 + 2 * Sci(0, 1) * r1) + Sci(1, 1) * r1 * r1;
      acc.cost += (nu + 2) * mc / (nu + mc);
      // J^T W J and J^T W r with W = w S^-1, J = [JI; JZ].
      const double a = w * Si(0, 0), bb = w * Si(0, 1), c = w * Si(1, 1);
      double u[6], v[6];
      for (int k = 0; k < 6; ++k) u[k] = a * JI[k] + bb * JZ[k], v[k] = bb * JI[k] + c * JZ[k];
      for (int p = 0, k = 0; p < 6; ++p)
        for (int qq = p; qq < 6; ++qq, ++k) acc.H[k] += JI[p] * u[qq] + JZ[p] * v[qq];
      for (int k = 0; k < 6; ++k) acc.g[k] += u[k] * r0 + v[k] * r1;
    } else {
      const double m = r0 * r0 * s00;
      const double w = in.weighted ? (nu + 1) / (nu + m) : 1.0;
      acc.c1 += w * r0 * r0, acc.m1 += 1;
      if (!in.normal_equations) continue;
      const double mc = r0 * r0 * sc00;
      acc.cost += (nu + 1) * mc / (nu + mc);
      const double s = w * s00;
      for (int p = 0, k = 0; p < 6; ++p) {
        const double sj = s * JI[p];
        for (int qq = p; qq < 6; ++qq, ++k) acc.H[k] += sj * JI[qq];
        acc.g[p] += sj * r0;
      }
    }
  }
  return acc;
}

// The same loop compiled for AVX2 + FMA too, taken where the processor has them and the
// ops' switch allows (MVCNET_OPS_SIMD=0 or cpu::set_simd_enabled(false) force the
// portable loop; Debian builds for plain x86-64): a quarter less time per frame pair.
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2,fma"))) Accumulation accumulate_points_avx2(const PassInput& in,
                                                                        const PassConstants& k,
                                                                        int64_t b, int64_t e) {
  return accumulate_points(in, k, b, e);
}
Accumulation accumulate_range(const PassInput& in, const PassConstants& k, int64_t b, int64_t e) {
  return cpu::simd_enabled() ? accumulate_points_avx2(in, k, b, e)
                                 : accumulate_points(in, k, b, e);
}
#else
Accumulation accumulate_range(const PassInput& in, const PassConstants& k, int64_t b, int64_t e) {
  return accumulate_points(in, k, b, e);
}
#endif

// One parallel pass: residuals, t weights, normal equations, cost and moments.
// The residuals are never stored: the geometric Jacobian is built at the current warp
// and consumed on the spot.
Accumulation accumulate(const PassInput& in) {
  const PassConstants k(in);
  std::vector<std::pair<int64_t, Accumulation>> parts;
  std::mutex mu;
  at::parallel_for(0, int64_t(in.points->size()), 2048, [&](int64_t b, int64_t e) {
    const Accumulation acc = accumulate_range(in, k, b, e);
    std::lock_guard<std::mutex> lock(mu);
    parts.emplace_back(b, acc);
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
void update_scale(const Accumulation& a, Eigen::Matrix2d& S) {
  if (a.m2 > 10) {
    S << a.C2[0] / a.m2, a.C2[1] / a.m2, a.C2[1] / a.m2, a.C2[2] / a.m2;
    S += Eigen::Matrix2d::Identity() * 1e-10;
  } else if (a.m1 > 10) {
    S(0, 0) = a.c1 / a.m1 + 1e-10;
  }
}

}  // namespace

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
  if (options_.levels < 1 || options_.max_iterations.empty() || options_.subsample.empty() ||
      *std::min_element(options_.subsample.begin(), options_.subsample.end()) < 1 ||
      !(options_.nu > 0))
    throw std::invalid_argument(
        "OdometryOptions: levels >= 1, max_iterations and subsample non-empty (subsample >= 1) "
        "and nu > 0 are required");
}
DenseOdometry::~DenseOdometry() = default;

int DenseOdometry::finest_level(size_t levels, int width) const {
  int l = options_.finest_level;
  if (l < 0)
    for (l = 0; l + 1 < int(levels) && (width >> l) > 320;) ++l;
  return std::min<int>(l, int(levels) - 1);
}

namespace {
void check_times(const RgbdFrame& f, const char* which) {
  if (!std::isfinite(f.time) || !std::isfinite(f.depth_delay) || std::abs(f.depth_delay) > 1)
    throw std::invalid_argument(std::string("DenseOdometry: the ") + which +
                                " frame's 'time' and 'depth_delay' must be finite seconds, "
                                "the delay within 1 s (got " +
                                std::to_string(f.time) + ", " + std::to_string(f.depth_delay) +
                                ")");
}
}  // namespace

void DenseOdometry::set_reference(const RgbdFrame& ref) {
  check_times(ref, "reference");
  if (!reference_) reference_ = std::make_unique<ReferenceFrame>();
  auto& r = *reference_;
  const auto pyr =
      cache_->holds(ref) ? cache_->pyramid : pyramid(ref, options_.levels, options_.min_level_size);
  r.levels.resize(pyr.size());  // buffers of the previous reference are reused
  const int finest = finest_level(pyr.size(), pyr[0].I.cols);
  for (size_t l = 0; l < pyr.size(); ++l) {
    const Image& im = pyr[l];
    auto& L = r.levels[l];
    L.cam = im.cam;
    L.I = im.I;
    L.Pd.clear(), L.pixel.clear(), L.smooth.clear();
    const double fx = im.cam.fx, fy = im.cam.fy, cx = im.cam.cx, cy = im.cam.cy;
    const auto& subsample = options_.subsample;
    const int k =
        int(l) < finest ? 1 : subsample[std::min<size_t>(l - finest, subsample.size() - 1)];
    for (int v = 1; v + 1 < im.I.rows && int(l) >= finest; ++v) {
      const float *z = im.Z.ptr<float>(v), *za = im.Z.ptr<float>(v - 1),
                  *zb = im.Z.ptr<float>(v + 1);
      for (int u = 1; u + 1 < im.I.cols; ++u) {
        if (k > 1 && (u + v * ((k + 1) / 2)) % k) continue;
        const double Z = z[u];
        if (!(Z >= options_.min_depth && Z <= options_.max_depth)) continue;
        L.Pd.emplace_back((u - cx) / fx * Z, (v - cy) / fy * Z, Z);
        L.pixel.emplace_back(u, v);
        const float zl = z[u - 1], zr = z[u + 1], zu = za[u], zd = zb[u];
        const bool smooth = zl > 0 && zr > 0 && zu > 0 && zd > 0 && std::abs(zr - zl) < 0.1 * Z &&
                            std::abs(zd - zu) < 0.1 * Z;
        L.smooth.push_back(smooth && options_.use_depth);
      }
    }
    L.place(geometry::Pose::Identity(), true);
    if (int(l) == finest) r.points_with_depth = int(L.Pd.size());
  }
  reference_time_ = ref.time;
  reference_delay_ = ref.depth_delay;
}

OdometryResult DenseOdometry::track(const RgbdFrame& cur, const geometry::Pose& initial) {
  if (!reference_) throw std::logic_error("DenseOdometry::track: call set_reference first");
  check_times(cur, "current");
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
  Mat6 H_final = Mat6::Zero();
  int final_count = 0;
  double final_error = 0;

  const double interval = cur.time - reference_time_;
  const bool compensate = options_.compensate_depth_delay && interval != 0 &&
                          std::abs(interval) <= options_.max_delay_interval &&
                          (reference_delay_ != 0 || cur.depth_delay != 0);
  const int finest = finest_level(reference_->levels.size(), int(reference_->levels[0].cam.width));
  PassInput in;
  in.nu = options_.nu;
  in.occlusion_ratio = options_.occlusion_ratio;
  in.S = Eigen::Matrix2d::Identity() * 1e-2;
  bool scale_started = false;
  for (int l = int(reference_->levels.size()) - 1; l >= finest; --l) {
    auto& L = reference_->levels[l];
    // The reference depth, taken reference_delay_ after its colour image, moved back to
    // the colour instant: T(a)^-1 with T(a) the motion over the fraction a of the pair.
    if (compensate && reference_delay_ != 0)
      L.place(fraction_of(T, reference_delay_ / interval).inverse(), false);
    else if (!L.placed_in_sync)
      L.place(geometry::Pose::Identity(), true);
    in.points = &L.points;
    in.current = &pyr[l];
    // The current depth is seen cur.depth_delay after its colour image: points in the
    // current colour camera are moved by T(1 + a) T^-1 = T(a) before the depth lookup.
    auto set_pose = [&](const geometry::Pose& pose) {
      in.T = pose;
      in.delay = compensate && cur.depth_delay != 0;
      in.C = in.delay ? fraction_of(pose, cur.depth_delay / interval) : geometry::Pose::Identity();
    };
    set_pose(T);
    if (!scale_started) {  // the first scale: the plain moment, then fixed-point steps
      in.weighted = in.normal_equations = false;
      update_scale(accumulate(in), in.S);
      in.weighted = true;
      for (int k = 0; k < 2; ++k) update_scale(accumulate(in), in.S);
      scale_started = true;
    }
    in.weighted = in.normal_equations = true;
    in.S_cost = in.S;  // the step test compares costs under one scale per level
    const int max_it =
        options_.max_iterations[std::min<size_t>(l - finest, options_.max_iterations.size() - 1)];
    double prev_cost = std::numeric_limits<double>::infinity();
    geometry::Pose T_prev = T;
    for (int it = 0; it < max_it; ++it) {
      set_pose(T);
      const Accumulation a = accumulate(in);
      if (a.valid < 6) break;
      const double cost = a.cost / a.valid;
      if (it > 0 && cost > prev_cost) {  // the last step made it worse: undo, next level
        T = T_prev;
        break;
      }
      update_scale(a, in.S);  // re-estimated every iteration, used by the next
      prev_cost = cost;
      ++result.iterations;
      const Mat6 H = a.hessian();
      if (l == finest) H_final = H, final_count = a.valid, final_error = cost;
      const Vec6 xi = H.ldlt().solve(Eigen::Map<const Vec6>(a.g));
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
