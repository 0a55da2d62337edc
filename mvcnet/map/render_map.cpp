#include "mvcnet/map/render_map.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "mvcnet/io/palette.h"

namespace mvcnet::map {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFieldOfViewDeg = 50;  // of the perspective view
constexpr double kElevationDeg = 40;    // the perspective camera's angle above the horizon
constexpr double kAmbient = 0.35;       // shading: ambient + (1 - ambient) |n . l|

struct Camera {
  Eigen::Matrix3d R;  // world -> camera rows: right, down, forward
  Eigen::Vector3d eye;
  double f = 1;
  bool orthographic = false;
  double scale = 1;  // orthographic pixels per metre
  Eigen::Vector2d centre;
  bool cull_back = false;
};

int face_label(const io::LabelledMesh& m, const Eigen::Vector3i& t) {
  const int a = m.labels[size_t(t[0])], b = m.labels[size_t(t[1])], c = m.labels[size_t(t[2])];
  return (b == c) ? b : a;  // the majority, else the first vertex's
}

void rasterise(const io::LabelledMesh& m, const Camera& cam, const std::vector<char>& keep,
               const Eigen::Vector3d& light, cv::Mat& image) {
  const int W = image.cols, H = image.rows;
  cv::Mat_<float> zbuf(H, W, std::numeric_limits<float>::infinity());
  const auto& palette = io::nyu13_palette_rgb();
  std::vector<Eigen::Vector3d> screen(m.positions.size());
  for (size_t i = 0; i < m.positions.size(); ++i) {
    const Eigen::Vector3d q = cam.R * (m.positions[i].cast<double>() - cam.eye);
    if (cam.orthographic)
      screen[i] = {cam.centre.x() + cam.scale * q.x(), cam.centre.y() + cam.scale * q.y(), q.z()};
    else
      screen[i] = q.z() > 1e-3 ? Eigen::Vector3d(cam.centre.x() + cam.f * q.x() / q.z(),
                                                 cam.centre.y() + cam.f * q.y() / q.z(), q.z())
                               : Eigen::Vector3d(0, 0, -1);
  }
  for (size_t ti = 0; ti < m.triangles.size(); ++ti) {
    if (!keep[ti]) continue;
    const auto& t = m.triangles[ti];
    const Eigen::Vector3d &a = screen[size_t(t[0])], &b = screen[size_t(t[1])],
                          &c = screen[size_t(t[2])];
    if (a.z() < 0 || b.z() < 0 || c.z() < 0) continue;
    const Eigen::Vector3d pa = m.positions[size_t(t[0])].cast<double>(),
                          pb = m.positions[size_t(t[1])].cast<double>(),
                          pc = m.positions[size_t(t[2])].cast<double>();
    const Eigen::Vector3d n = (pb - pa).cross(pc - pa);
    if (n.squaredNorm() == 0) continue;
    const Eigen::Vector3d to_eye = cam.orthographic ? Eigen::Vector3d(-cam.R.row(2).transpose())
                                                    : Eigen::Vector3d(cam.eye - pa);
    if (cam.cull_back && n.dot(to_eye) < 0) continue;
    const int label = face_label(m, t);
    const cv::Vec3b rgb = label >= 0 && label < int(palette.size()) ? palette[size_t(label)]
                                                                    : cv::Vec3b(128, 128, 128);
    const double shade = kAmbient + (1 - kAmbient) * std::abs(n.normalized().dot(light));
    const cv::Vec3b bgr(cv::saturate_cast<uchar>(rgb[2] * shade),
                        cv::saturate_cast<uchar>(rgb[1] * shade),
                        cv::saturate_cast<uchar>(rgb[0] * shade));
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, int(std::floor(std::min({a.x(), b.x(), c.x()})))),
              x1 = std::min(W - 1, int(std::ceil(std::max({a.x(), b.x(), c.x()})))),
              y0 = std::max(0, int(std::floor(std::min({a.y(), b.y(), c.y()})))),
              y1 = std::min(H - 1, int(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
        const double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = float(w0 * a.z() + w1 * b.z() + w2 * c.z());
        if (z >= zbuf(y, x)) continue;
        zbuf(y, x) = z;
        image.at<cv::Vec3b>(y, x) = bgr;
      }
  }
}

}  // namespace

cv::Mat render_map(const io::LabelledMesh& m, const Eigen::Vector3d& up_in,
                   const Eigen::Vector3d& viewpoint, const std::vector<std::string>& class_names,
                   const RenderOptions& o, const std::string& where) {
  if (m.triangles.empty() || m.labels.size() != m.positions.size())
    throw std::invalid_argument(where + ": the map has no labelled triangles to render");
  const Eigen::Vector3d up = up_in.normalized();
  // Horizontal axes: any two perpendicular to up.
  const Eigen::Vector3d helper =
      std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d h1 = up.cross(helper).normalized(), h2 = up.cross(h1);
  // The horizontal axes along the map's principal directions, so walls run along the
  // picture's edges.
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : m.positions)
    mean += Eigen::Vector2d(h1.dot(p.cast<double>()), h2.dot(p.cast<double>()));
  mean /= double(m.positions.size());
  for (const auto& p : m.positions) {
    const Eigen::Vector2d q =
        Eigen::Vector2d(h1.dot(p.cast<double>()), h2.dot(p.cast<double>())) - mean;
    cov += q * q.transpose();
  }
  const Eigen::Vector2d major =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvectors().col(1);
  const Eigen::Vector3d ax = (major.x() * h1 + major.y() * h2).normalized(), ay = up.cross(ax);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  for (const auto& p : m.positions) {
    const Eigen::Vector3d q(ax.dot(p.cast<double>()), ay.dot(p.cast<double>()),
                            up.dot(p.cast<double>()));
    lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  }
  const double cut = lo.z() + o.cut * (hi.z() - lo.z());
  std::vector<char> below(m.triangles.size(), 1);
  for (size_t i = 0; i < m.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (up.dot(m.positions[size_t(m.triangles[i][k])].cast<double>()) > cut) below[i] = 0;
  const Eigen::Vector3d centre_h = (lo + hi) / 2;
  const Eigen::Vector3d centre = centre_h.x() * ax + centre_h.y() * ay + centre_h.z() * up;
  const Eigen::Vector3d light = (up + 0.4 * ax + 0.25 * ay).normalized();
  const int W = o.width, H = o.height;

  cv::Mat top(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  {
    Camera cam;
    cam.orthographic = true;
    // Looking down: right = ax, down = -ay, forward = -up.
    cam.R.row(0) = ax.transpose();
    cam.R.row(1) = -ay.transpose();
    cam.R.row(2) = -up.transpose();
    cam.eye = centre + up * (hi.z() - lo.z() + 1);
    const double extent_x = std::max(hi.x() - lo.x(), 1e-3),
                 extent_y = std::max(hi.y() - lo.y(), 1e-3);
    cam.scale = 0.92 * std::min(W / extent_x, H / extent_y);
    cam.centre = {W / 2.0, H / 2.0};
    rasterise(m, cam, below, light, top);
  }
  cv::Mat side(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  {
    Camera cam;
    const double elevation = kElevationDeg * kPi / 180;
    Eigen::Vector3d back = viewpoint - centre;
    back -= up.dot(back) * up;
    if (back.norm() < 1e-6) back = -(ax + ay);
    back.normalize();
    const Eigen::Vector3d dir =
        (std::cos(elevation) * back + std::sin(elevation) * up).normalized();
    const double radius = 0.5 * (hi - lo).norm();
    const double half_fov = 0.5 * kFieldOfViewDeg * kPi / 180;
    cam.eye = centre + dir * (radius / std::sin(half_fov));
    const Eigen::Vector3d forward = (centre - cam.eye).normalized();
    const Eigen::Vector3d right = forward.cross(up).normalized();
    const Eigen::Vector3d down = forward.cross(right);
    cam.R.row(0) = right.transpose();
    cam.R.row(1) = down.transpose();
    cam.R.row(2) = forward.transpose();
    cam.f = 0.5 * std::min(W, H) / std::tan(half_fov);
    cam.centre = {W / 2.0, H / 2.0};
    cam.cull_back = true;
    rasterise(m, cam, below, light, side);
  }

  // The legend: the classes present, in the paper's colours.
  std::vector<int> present;
  for (const int l : m.labels)
    if (l >= 1 && l <= int(class_names.size()) &&
        std::find(present.begin(), present.end(), l) == present.end())
      present.push_back(l);
  std::sort(present.begin(), present.end());
  const int rows = std::max<int>(1, int(present.size() + 6) / 7);
  cv::Mat legend(24 * rows + 8, 2 * W, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto& palette = io::nyu13_palette_rgb();
  for (size_t i = 0; i < present.size(); ++i) {
    const int x = 8 + int(i % 7) * (2 * W - 16) / 7, y = 8 + int(i / 7) * 24;
    const cv::Vec3b rgb =
        present[i] < int(palette.size()) ? palette[size_t(present[i])] : cv::Vec3b(128, 128, 128);
    cv::rectangle(legend, {x, y}, {x + 16, y + 16}, cv::Scalar(rgb[2], rgb[1], rgb[0]), cv::FILLED);
    cv::putText(legend, class_names[size_t(present[i] - 1)], {x + 22, y + 14},
                cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::Mat views, out;
  cv::hconcat(top, side, views);
  cv::vconcat(views, legend, out);
  return out;
}

}  // namespace mvcnet::map
