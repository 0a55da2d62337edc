#pragma once

#include <vector>

#include "mvcnet/data/synth/scene.h"
#include "mvcnet/geometry/se3.h"

namespace mvcnet::data::synth {

// A smooth hand-held camera path at `fps`: the position wanders inside the room (sums
// of slow sinusoids, about 0.1-0.5 m/s, kept 0.75 m from the walls at 1.2-1.7 m
// height) while the view turns from one piece of furniture to the next with a little
// hand shake (about 10-50 deg/s). Poses are T_world_cam, camera x right, y down, z forward.
std::vector<geometry::Pose> make_trajectory(const Scene& scene, int frames, double fps,
                                            uint64_t seed);

}  // namespace mvcnet::data::synth
