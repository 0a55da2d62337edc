#include "mvcnet/pose/depth_sync.h"

#include <cmath>

namespace mvcnet::pose {

RgbdFrame synchronise_depth(const RgbdFrame& frame, const geometry::Pose& T_next_this,
                            double interval) {
  if (frame.depth_delay == 0 || interval == 0 || !std::isfinite(interval)) return frame;
  // Points of the colour camera seen from the depth camera: T(a), a = delay / interval
  // (as DenseOdometry moves the current depth lookup). Depth points go back by T(a)^-1.
  const geometry::Pose T_color_depth =
      geometry::fraction_of(T_next_this, frame.depth_delay / interval).inverse();
  const Eigen::Matrix3f R = T_color_depth.rotation().cast<float>();
  const Eigen::Vector3f t = T_color_depth.translation().cast<float>();
  const auto& c = frame.camera;
  const float fx = float(c.fx), fy = float(c.fy), cx = float(c.cx), cy = float(c.cy);
  cv::Mat depth(frame.depth.size(), CV_32F, cv::Scalar(0));
  for (int v = 0; v < frame.depth.rows; ++v) {
    const float* row = frame.depth.ptr<float>(v);
    for (int u = 0; u < frame.depth.cols; ++u) {
      const float z = row[u];
      if (!(z > 0)) continue;
      const Eigen::Vector3f P = R * Eigen::Vector3f((u - cx) / fx * z, (v - cy) / fy * z, z) + t;
      if (!(P.z() > 0)) continue;
      const int x = int(std::lround(fx * P.x() / P.z() + cx)),
                y = int(std::lround(fy * P.y() / P.z() + cy));
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
      float& out = depth.at<float>(y, x);
      if (out == 0 || P.z() < out) out = P.z();  // the nearest surface hides the others
    }
  }
  RgbdFrame synchronised = frame;
  synchronised.depth = depth;
  synchronised.depth_delay = 0;
  return synchronised;
}

}  // namespace mvcnet::pose
