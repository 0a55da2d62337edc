// mvcnet-track's job on a folder in the TUM layout (TUM RGB-D, mvcnet-synth scenes and
// mvcnet-prepare-nyu scenes all are): the frame-to-frame trajectory, one sequence file
// per keyframe with the tracked frames around it, a summary, and optionally the
// benchmark metrics against a ground-truth trajectory.
#pragma once

#include <string>

#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/pose/keyframe_tracker.h"

namespace mvcnet::pose {

struct TrackDatasetOptions {
  std::string dataset;         // folder with rgb.txt, depth.txt (camera.yaml or a TUM name)
  std::string keyframes_file;  // lines whose first field is a keyframe timestamp ('#' comments)
  int keyframe_every = 30;     // when no keyframes file: every K frames, from K/2
  std::string camera_file;     // a camera.yaml to use instead of the folder's (--camera)
  std::string out;
  std::string evaluate;  // ground-truth trajectory (TUM format), optional
  TrackerOptions tracker;
  bool progress = true;
};

// The benchmark's numbers for one trajectory (with `evaluate`).
struct TrajectoryScores {
  double rpe_frame_t = 0, rpe_frame_r_deg = 0, rpe_second_t = 0, rpe_second_r_deg = 0, ate = 0;
  double keyframe_ate = 0;  // ATE of the keyframes alone (their own alignment)
};

struct TrackDatasetSummary {
  int frames = 0, keyframes = 0, tracked = 0, failed = 0, odometry_failures = 0;
  double ms_per_pair = 0;
  // The keyframe pose graph (tracker.graph.enabled): edges by source, loop alignments
  // tried and refused, how the optimisation ended, its time.
  bool graph = false;
  int aligned_edges = 0, chained_edges = 0, loop_edges = 0, loop_candidates = 0;
  PoseGraphTermination graph_termination = PoseGraphTermination::kNothingToSolve;
  double graph_seconds = 0;
  TrajectoryScores chained, optimised;  // with `evaluate`; optimised = chained without graph
};

// Frame i of the dataset, decoded and checked, with its colour time and depth delay (so
// that the odometry moves the depth to the colour instant). Errors name the file.
RgbdFrame read_tum_frame(const data::TumDataset& dataset, size_t i);

// Writes OUT/trajectory_chained.txt (every frame's camera-to-world pose, chained frame to
// frame, first frame = identity; a failed pair keeps the previous motion and is
// counted), OUT/trajectory.txt (the same moved with the keyframe pose graph; the chained
// one when the graph is off), OUT/pose_graph.json, OUT/sequences/<keyframe
// timestamp>.yaml (version 2: with the keyframe's optimised world pose), OUT/summary.json
// and, with `evaluate`, OUT/evaluation.json (both trajectories) and OUT/trajectory.png.
// All written atomically.
TrackDatasetSummary track_dataset(const TrackDatasetOptions& options);

}  // namespace mvcnet::pose
