// mvcnet-live's settings: the stream (frame_source.h), the `tracker` section of
// mvcnet-track's config, the `map`, `render` and `evaluate` sections of mvcnet-map's, and
// a `live` section of its own (configs/live.yaml documents every key with its default).
#pragma once

#include <string>

#include "mvcnet/config/config.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/live/frame_source.h"
#include "mvcnet/map/map_options.h"
#include "mvcnet/pose/keyframe_tracker.h"

namespace mvcnet::live {

enum class ViewPoses {
  // A view's pose towards its keyframe from the frame-to-frame chain, known as soon as
  // the view is tracked: each prediction is fused into the keyframe when it arrives.
  kChained,
  // Every view of a keyframe aligned to it (pose::track_keyframe, mvcnet-track's
  // sequences) once the last view of its window is tracked: R alignments more per
  // keyframe, on a stage of their own.
  kAligned,
};
const char* to_string(ViewPoses poses);

struct LiveOptions {
  SourceOptions source;
  std::string model;  // an mvcnet-export model or a checkpoint (model::Predictor::load)
  std::string out;
  // A keyframe every K frames from K/2, mvcnet-track's --keyframe-every rule; the views of
  // a keyframe are the frames within tracker.radius of it.
  int keyframe_every = 30;
  pose::TrackerOptions tracker;  // tracker.graph is not used: the map takes the poses online
  map::MapOptions map;
  ViewPoses view_poses = ViewPoses::kChained;
  // Views per warped sum: mvcnet-fuse's --batch default, so that a keyframe's fused scores
  // are summed in the same order (deterministic mode equals mvcnet-fuse bit for bit).
  int fuse_batch = 8;
  // Capacities of the queues into tracking (frames wait: tracking never skips one) and
  // into segmentation (a frame that finds it full is not segmented; a keyframe takes the
  // place of the newest other frame).
  int frame_queue = 4, segment_queue = 2;
  int map_queue = 256;  // events into fusion and the map (small: a pointer each)
  // A test hook: the segmenter sleeps this long per frame (a slow network).
  double segment_delay_ms = 0;
  // Every frame processed, nothing skipped (every queue waits), so that the outputs equal
  // mvcnet-track (tracker.graph.enabled false) + mvcnet-fuse + mvcnet-map on the same frames.
  bool deterministic = false;
  // map.ply and map.png replaced (atomically) every this many seconds / keyframes (0: off).
  double snapshot_seconds = 10;
  int snapshot_keyframes = 0;
  double progress_seconds = 2;  // a progress line this often (0: none)
  int threads = 1;              // OpenMP threads of each stage
  bool progress = true;
  std::string config_yaml;  // the resolved configuration, recorded in summary.json
  // The run's inputs, which --out must not be or hold (io::claim_output_folder; claimed
  // once the stream and the model are checked).
  std::vector<io::InputPath> inputs;
};

// Reads the `live`, `tracker`, `map`, `render` and `evaluate` sections into `o`; errors
// name the file and key.
void read_live_config(config::Section root, LiveOptions& o);
// The `live` section alone (configs/live.yaml documents it).
void read_live_section(config::Section live, LiveOptions& o);

}  // namespace mvcnet::live
