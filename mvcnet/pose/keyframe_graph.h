// The keyframe pose graph of a tracked sequence, as DVO SLAM builds it (Kerl, Sturm and
// Cremers, IROS 2013): edges between consecutive keyframes and to earlier keyframes
// with enough overlap (found by position, verified by alignment), each with the
// odometry's information matrix, optimised over SE(3) (pose_graph.h). Frames keep their
// pose relative to their nearest keyframe.
#pragma once

#include <functional>
#include <vector>

#include "mvcnet/pose/dense_odometry.h"
#include "mvcnet/pose/pose_graph.h"

namespace mvcnet::pose {

struct GraphOptions {
  bool enabled = true;  // false: the chained odometry is the trajectory
  // An alignment between two keyframes becomes an edge when it and the reverse one
  // succeed with at least this share of the reference keyframe's points matched.
  double min_valid_ratio = 0.5;
  // Consecutive keyframes: aligned directly (true), or joined by the chained odometry
  // with its information propagated along the chain (false, the default: on fr1_rpy_400
  // and fr1_desk_9 the direct alignment of keyframes 3-20 frames apart gave the worse
  // ATE; docs/design.md, Pose).
  bool align_consecutive = false;
  // The alignment the other way round must agree within this (metres, degrees).
  double max_disagreement = 0.005, max_disagreement_deg = 0.25;
  // Earlier keyframes (not the previous one) within this distance and rotation of a
  // keyframe, by the chained estimate, are tried as loop edges, nearest first.
  double loop_max_distance = 0.5;  // metres
  double loop_max_angle_deg = 30;
  int loop_candidates = 5;  // at most this many per keyframe
  // Only keyframes at least this much earlier are loop candidates: nearer ones are the
  // odometry's (chained) business, as loop detection in SLAM systems skips recent
  // keyframes. Measured on the shared TUM sequences (no revisits): with 0, the loop
  // edges between keyframes 6-20 frames apart made ATE slightly worse (docs/design.md, Pose).
  double loop_min_seconds = 2.0;
  int max_iterations = 100;
};

enum class EdgeSource {
  kAligned,  // consecutive keyframes aligned directly, started from the chained estimate
  kChained,  // consecutive keyframes joined by the chained frame-to-frame odometry, its
             // information propagated along the chain (also where an alignment failed)
  kLoop,     // an earlier keyframe, aligned and verified
};
const char* to_string(EdgeSource source);  // "aligned", "chained", "loop"

struct KeyframeEdge {
  PoseGraphEdge edge;  // reference = the earlier keyframe (its position in `keyframes`)
  EdgeSource source = EdgeSource::kAligned;
  double valid_ratio = 0;  // of the alignment (0 for chained edges)
};

struct KeyframeGraph {
  std::vector<int> keyframes;                       // frame indices, ascending
  std::vector<geometry::Pose> T_world_key_chained;  // the chained odometry's
  std::vector<KeyframeEdge> edges;
  int loop_candidates = 0, loops_rejected = 0;  // loop alignments tried, and refused
  PoseGraphResult result;                       // result.T_world_key: optimised
};

// `times`: every frame's colour time (seconds); `chained`: every frame's T_world_frame,
// chained frame to frame; `pair_information[i]`: the information of the alignment of
// frame i to frame i - 1 (entry 0 unused; a zero matrix for a pair that failed).
// `frame(i)` loads frame i; keyframes are sorted and made unique.
KeyframeGraph build_keyframe_graph(const std::function<RgbdFrame(int)>& frame,
                                   std::vector<int> keyframes, const std::vector<double>& times,
                                   const std::vector<geometry::Pose>& chained,
                                   const std::vector<Matrix6d>& pair_information,
                                   const GraphOptions& options,
                                   const OdometryOptions& odometry_options);

// The information of the chained relative pose T_to_from = chained[to]^-1 chained[from]
// (from < to): the pairs' covariances moved to its end with the SE(3) adjoint and
// summed. A failed pair (zero information) counts with kFailedPairCovariance.
Matrix6d chained_information(const std::vector<geometry::Pose>& chained,
                             const std::vector<Matrix6d>& pair_information, int from, int to);

// Every frame moved with its nearest keyframe (the earlier one on a tie):
// T_world_key' T_world_key^-1 T_world_frame, with T_world_key from `chained`.
std::vector<geometry::Pose> apply_keyframe_poses(const std::vector<geometry::Pose>& chained,
                                                 const std::vector<int>& keyframes,
                                                 const std::vector<geometry::Pose>& T_world_key);

}  // namespace mvcnet::pose
