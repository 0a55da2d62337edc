#include "mvcnet/pose/trajectory_metrics.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "mvcnet/io/image_io.h"

namespace mvcnet::pose {
namespace {

const geometry::Pose* nearest(const Trajectory& t, double time, double max_dt) {
  auto it = std::lower_bound(t.begin(), t.end(), time,
                             [](const auto& a, double v) { return a.first < v; });
  const std::pair<double, geometry::Pose>* best = nullptr;
  if (it != t.end()) best = &*it;
  if (it != t.begin() && (!best || time - std::prev(it)->first < best->first - time))
    best = &*std::prev(it);
  return best && std::abs(best->first - time) <= max_dt ? &best->second : nullptr;
}

}  // namespace

RpeResult relative_pose_error(const Trajectory& est, const Trajectory& truth, double delta,
                              int frames, double max_dt) {
  RpeResult r;
  double t2 = 0, r2 = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    size_t j = i;
    if (frames > 0) {
      j = i + frames;
      if (j >= est.size()) break;
    } else {
      while (j < est.size() && est[j].first - est[i].first < delta - 1e-6) ++j;
      if (j >= est.size()) break;
    }
    const auto* qi = nearest(truth, est[i].first, max_dt);
    const auto* qj = nearest(truth, est[j].first, max_dt);
    if (!qi || !qj) continue;
    const geometry::Pose E =
        (qi->inverse() * *qj).inverse() * (est[i].second.inverse() * est[j].second);
    t2 += E.translation().squaredNorm();
    const double a = Eigen::AngleAxisd(E.rotation()).angle() * 180 / M_PI;
    r2 += a * a;
    ++r.pairs;
  }
  if (r.pairs)
    r.translation_rmse = std::sqrt(t2 / r.pairs), r.rotation_rmse_deg = std::sqrt(r2 / r.pairs);
  return r;
}

AteResult absolute_trajectory_error(const Trajectory& est, const Trajectory& truth, double max_dt) {
  std::vector<Eigen::Vector3d> a, b;  // estimate, truth
  for (const auto& [t, T] : est)
    if (const auto* q = nearest(truth, t, max_dt))
      a.push_back(T.translation()), b.push_back(q->translation());
  AteResult r;
  r.matched = int(a.size());
  if (a.size() < 3) return r;
  // Horn / Umeyama without scale: R, t minimising sum |b - (R a + t)|^2.
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= double(a.size());
  mb /= double(a.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) C += (b[i] - mb) * (a[i] - ma).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  r.T_truth_estimate.linear() = R;
  r.T_truth_estimate.translation() = mb - R * ma;
  double e2 = 0;
  for (size_t i = 0; i < a.size(); ++i)
    e2 += (b[i] - (R * a[i] + r.T_truth_estimate.translation())).squaredNorm();
  r.rmse = std::sqrt(e2 / a.size());
  return r;
}

void plot_trajectories(const Trajectory& est, const Trajectory& truth, const AteResult& ate,
                       const std::string& path) {
  std::vector<Eigen::Vector2d> pe, pt;
  for (const auto& [t, T] : est) pe.push_back((ate.T_truth_estimate * T).translation().head<2>());
  for (const auto& [t, T] : truth)
    if (!est.empty() && t >= est.front().first - 0.05 && t <= est.back().first + 0.05)
      pt.push_back(T.translation().head<2>());
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const auto* v : {&pe, &pt})
    for (const auto& p : *v) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const int size = 600, margin = 40;
  cv::Mat img(size, size, CV_8UC3, cv::Scalar(255, 255, 255));
  const double span = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1e-3});
  auto px = [&](const Eigen::Vector2d& p) {
    return cv::Point(int(margin + (p.x() - lo.x()) / span * (size - 2 * margin)),
                     int(size - margin - (p.y() - lo.y()) / span * (size - 2 * margin)));
  };
  for (size_t i = 1; i < pt.size(); ++i)
    cv::line(img, px(pt[i - 1]), px(pt[i]), cv::Scalar(60, 60, 60), 2, cv::LINE_AA);
  for (size_t i = 1; i < pe.size(); ++i)
    cv::line(img, px(pe[i - 1]), px(pe[i]), cv::Scalar(40, 40, 220), 2, cv::LINE_AA);
  cv::putText(img, "ground truth", {margin, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6,
              cv::Scalar(60, 60, 60), 2);
  cv::putText(img, "estimate (aligned)", {margin + 170, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6,
              cv::Scalar(40, 40, 220), 2);
  cv::putText(img, cv::format("ATE %.1f mm, top view (x, y), %.2f m across", 1e3 * ate.rmse, span),
              {margin, size - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1);
  io::write_png(path, img);
}

}  // namespace mvcnet::pose
