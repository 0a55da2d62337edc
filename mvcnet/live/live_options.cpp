#include "mvcnet/live/live_options.h"

#include "mvcnet/pose/odometry_config.h"

namespace mvcnet::live {

const char* to_string(ViewPoses poses) {
  return poses == ViewPoses::kChained ? "chained" : "aligned";
}

void read_live_config(config::Section root, LiveOptions& o) {
  o.tracker = pose::read_tracker_options(root.section("tracker"));
  o.map = map::read_map_options(root);
  if (o.map.geometry != "keyframes")
    throw config::ConfigError(root.section("map").where("geometry") +
                              ": mvcnet-live maps the keyframes' depth (map.geometry keyframes)");
  read_live_section(root.section("live"), o);
}

void read_live_section(config::Section s, LiveOptions& o) {
  o.view_poses =
      s.choice("view_poses", to_string(o.view_poses), {"chained", "aligned"}) == "chained"
          ? ViewPoses::kChained
          : ViewPoses::kAligned;
  o.fuse_batch = s.integer("fuse_batch", o.fuse_batch, 1, 1024);
  o.frame_queue = s.integer("frame_queue", o.frame_queue, 1, 100000);
  o.segment_queue = s.integer("segment_queue", o.segment_queue, 1, 100000);
  o.map_queue = s.integer("map_queue", o.map_queue, 16, 1000000);
  o.segment_delay_ms = s.number("segment_delay_ms", o.segment_delay_ms, 0, 1e6);
  o.snapshot_seconds = s.number("snapshot_seconds", o.snapshot_seconds, 0, 1e9);
  o.snapshot_keyframes = s.integer("snapshot_keyframes", o.snapshot_keyframes, 0, 1000000000);
  o.progress_seconds = s.number("progress_seconds", o.progress_seconds, 0, 1e9);
}

}  // namespace mvcnet::live
