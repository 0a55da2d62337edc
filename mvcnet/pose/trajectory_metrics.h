// The TUM RGB-D benchmark's trajectory metrics: relative pose error over a fixed
// time or frame delta, and the absolute trajectory error after rigid (Horn) alignment.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "mvcnet/geometry/se3.h"

namespace mvcnet::pose {

using Trajectory = std::vector<std::pair<double, geometry::Pose>>;  // (timestamp, T_world_cam)

struct RpeResult {
  double translation_rmse = 0;  // metres
  double rotation_rmse_deg = 0;
  int pairs = 0;
};
// E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) over estimate pairs (i, j) with t_j - t_i = delta
// (seconds; or exactly `frames` frames apart when frames > 0), ground truth associated
// by nearest timestamp within max_dt.
RpeResult relative_pose_error(const Trajectory& estimate, const Trajectory& truth,
                              double delta_seconds, int frames = 0, double max_dt = 0.02);

struct AteResult {
  double rmse = 0;  // metres, after alignment
  int matched = 0;
  geometry::Pose T_truth_estimate = geometry::Pose::Identity();  // the alignment
};
AteResult absolute_trajectory_error(const Trajectory& estimate, const Trajectory& truth,
                                    double max_dt = 0.02);

// Top view (x, y) of the aligned estimate and the ground truth, as a PNG.
void plot_trajectories(const Trajectory& estimate, const Trajectory& truth, const AteResult& ate,
                       const std::string& path);

}  // namespace mvcnet::pose
