// The `odometry` and `tracker` sections of a config (configs/track.yaml documents every
// key with its default).
#pragma once

#include "mvcnet/config/config.h"
#include "mvcnet/pose/keyframe_graph.h"
#include "mvcnet/pose/keyframe_tracker.h"

namespace mvcnet::pose {

OdometryOptions read_odometry_options(config::Section section);
// Reads the tracker keys and its nested `odometry` section.
TrackerOptions read_tracker_options(config::Section section);
// The `tracker.graph` section: the keyframe pose graph.
GraphOptions read_graph_options(config::Section section);

}  // namespace mvcnet::pose
