// Tracking the frames around a keyframe towards it (what the paper takes from DVO SLAM):
// frame-to-keyframe alignment started from the neighbour's estimate, frame-to-frame
// chaining as the fallback, and a direction stopped when tracking fails twice in a row
// or the overlap with the keyframe gets too small.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "mvcnet/pose/dense_odometry.h"
#include "mvcnet/pose/keyframe_graph.h"

namespace mvcnet::pose {

struct TrackerOptions {
  int radius = 15;               // frames tracked on either side of the keyframe
  double min_valid_ratio = 0.3;  // overlap below this ends a direction
  OdometryOptions odometry;
  GraphOptions graph;  // the keyframe pose graph of mvcnet-track (track_dataset)
};

struct TrackedFrame {
  int index = 0;  // frame index in the sequence of frames
  geometry::Pose T_key_frame = geometry::Pose::Identity();
  OdometryResult result;  // of the final alignment to the keyframe
};

struct KeyframeTrack {
  std::vector<TrackedFrame> frames;  // successfully tracked, in index order
  int failed = 0;                    // alignments that failed (left out)
  std::vector<std::string> reasons;  // one per failure: "frame J: " + describe(result)
};

// frame(i) loads frame i (0 <= i < count).
KeyframeTrack track_keyframe(const std::function<RgbdFrame(int)>& frame, int count, int keyframe,
                             const TrackerOptions& options);

}  // namespace mvcnet::pose
