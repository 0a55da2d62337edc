// mvcnet-live's job: an RGB-D stream turned into a labelled map while it runs, as
// pipeline stages on their own threads joined by bounded queues:
//
//   source --frames--> tracking --+--segment--> segmentation --+
//   (decode)   (waits)  (odometry, |  (may skip)  (the network)   |
//                        keyframes)+---------------------------+--+--> fusion + map
//                                  +--windows--> alignment ----+      (keyframe fusion,
//                                    (view_poses aligned)               TSDF + labels)
//
// Tracking takes every frame (its queue makes the source wait); a frame that finds the
// segmentation queue full is skipped for labels (a keyframe takes the place of the newest
// other frame), so a slow network costs labels, never poses. A keyframe's depth enters
// the map as soon as it is tracked; its labels once the views around it are fused.
// Outputs under OUT/ (all atomic): map.ply, points.ply, map.png (also as snapshots while
// it runs), volume.mvcmap (mvcnet-map --resume reads it), trajectory.txt (every frame,
// TUM format), sequences/<keyframe>.yaml (each labelled keyframe and its fused views),
// fused/ (mvcnet-fuse's layout: single/, fused/, color/, gt/, probabilities/, summary.json)
// and summary.json (counts, per-stage latency percentiles, the real-time factor).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "mvcnet/live/latency_stats.h"
#include "mvcnet/live/live_options.h"
#include "mvcnet/model/predictor.h"

namespace mvcnet::live {

struct LiveSummary {
  int frames = 0;                                        // tracked (every frame the source gave)
  int odometry_failures = 0;                             // pairs that kept the previous motion
  int keyframes = 0;                                     // their depth in the map
  int keyframes_labelled = 0, keyframes_unlabelled = 0;  // labels in the map, or skipped
  int segmented = 0;                                     // frames the network ran on
  int skipped = 0;  // frames skipped for labels (the segmentation queue was full)
  int views_fused = 0, views_skipped = 0;  // views of labelled keyframes
  int snapshots = 0;
  bool cut = false;           // stopped (SIGINT / SIGTERM) before the stream ended
  double stream_seconds = 0;  // from the first frame's timestamp to the last's
  double wall_seconds = 0;    // from the first frame's arrival to the last tracked
  double real_time_factor() const { return wall_seconds > 0 ? stream_seconds / wall_seconds : 0; }
  size_t peak_frame_queue = 0, peak_segment_queue = 0, peak_map_queue = 0;
  // The most frames and segmented frames fusion held at once (the open keyframes' views):
  // bounded by the radius and the queues, not by the stream's length.
  size_t peak_held_frames = 0, peak_held_scores = 0;
  int64_t map_bytes = 0, vertices = 0;
  LatencyStats arrival_to_tracked, track, segment, align, fuse, integrate_depth, integrate_labels;
  // From a keyframe's arrival: to its depth in the map, and to its labels in the map.
  LatencyStats depth_in_map, labels_in_map;
};

// Runs the stream to its end (or until `stop`), writes the outputs, returns the summary
// (also OUT/summary.json). `predictor` runs on its device; errors name the file.
std::unique_ptr<LiveSummary> run_live(const LiveOptions& options, model::Predictor& predictor,
                                      const std::atomic<bool>& stop);

}  // namespace mvcnet::live
