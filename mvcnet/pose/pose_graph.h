// A keyframe pose graph over SE(3), optimised with Ceres: the keyframes' world poses
// that best agree with the measured relative poses (the odometry's alignments between
// keyframes), each weighed by its information matrix, as DVO SLAM's keyframe graph does
// (Kerl, Sturm and Cremers, IROS 2013). The first keyframe is held fixed (the gauge).
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "mvcnet/geometry/se3.h"

namespace mvcnet::pose {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// One measured relative pose: what DenseOdometry gives for `current` tracked against
// `reference` (T_cur_ref maps reference points into the current camera) and the
// information matrix of its twist (v, w), for the perturbation T_cur_ref exp(d).
struct PoseGraphEdge {
  int reference = 0, current = 0;  // keyframe indices into the graph's poses
  geometry::Pose T_cur_ref = geometry::Pose::Identity();
  Matrix6d information = Matrix6d::Identity();
};

struct PoseGraphOptions {
  int max_iterations = 100;  // Levenberg-Marquardt iterations
};

// How the optimisation ended.
enum class PoseGraphTermination {
  kConverged,       // Ceres' function, gradient or parameter tolerance was reached
  kMaxIterations,   // the iteration limit came first (the poses are the last iterate)
  kFailed,          // Ceres reported a failure: the initial poses are returned
  kNothingToSolve,  // fewer than two keyframes or no edge: the initial poses are returned
};
const char* to_string(PoseGraphTermination termination);

struct PoseGraphResult {
  std::vector<geometry::Pose> T_world_key;  // optimised, the first equal to the initial one
  PoseGraphTermination termination = PoseGraphTermination::kNothingToSolve;
  int iterations = 0;
  // Sum of d^T information d over the edges, d the twist of the edge's error
  // T_cur_ref^-1 (T_world_cur^-1 T_world_ref) (first order: translation, 2 vec(q)).
  double initial_cost = 0, final_cost = 0;
  std::vector<double> edge_costs;  // each edge's term at the end, in the order given
  std::string report;              // Ceres' one-line summary
};

// Validates the edges (indices in range and distinct, finite rigid poses, a symmetric
// positive semi-definite information matrix): errors name the edge. `T_world_key` is
// the starting point (e.g. the chained odometry).
PoseGraphResult optimize_pose_graph(const std::vector<geometry::Pose>& T_world_key,
                                    const std::vector<PoseGraphEdge>& edges,
                                    const PoseGraphOptions& options = {});

// The twist error of one edge at the given poses, as the optimiser weighs it.
Eigen::Matrix<double, 6, 1> edge_error(const PoseGraphEdge& edge, const geometry::Pose& T_world_ref,
                                       const geometry::Pose& T_world_cur);

}  // namespace mvcnet::pose
