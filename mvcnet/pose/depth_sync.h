// A frame's depth map moved to its colour instant, for alignments of frames too far
// apart for DenseOdometry's own delay compensation (which takes the velocity from the
// pair it aligns): here the velocity comes from the frame's neighbour, e.g. by the
// chained odometry, as the keyframe pose graph has it.
#pragma once

#include "mvcnet/pose/dense_odometry.h"

namespace mvcnet::pose {

// `T_next_this`: the motion from this frame to a neighbour `interval` seconds later
// (negative: earlier), mapping this frame's points into the neighbour's camera. The
// depth, seen frame.depth_delay after the colour image, is forward-warped (nearest
// surface kept) to the colour instant under a constant velocity; the result's
// depth_delay is 0. Frames without a delay, or an interval of 0, are returned as they are.
RgbdFrame synchronise_depth(const RgbdFrame& frame, const geometry::Pose& T_next_this,
                            double interval);

}  // namespace mvcnet::pose
