#include "mvcnet/pose/keyframe_tracker.h"

#include <algorithm>

namespace mvcnet::pose {

KeyframeTrack track_keyframe(const std::function<RgbdFrame(int)>& frame, int count, int key,
                             const TrackerOptions& o) {
  KeyframeTrack out;
  DenseOdometry to_key(o.odometry), to_neighbour(o.odometry);
  const RgbdFrame key_frame = frame(key);
  to_key.set_reference(key_frame);
  for (int dir : {-1, 1}) {
    geometry::Pose T_prev_key =
        geometry::Pose::Identity();  // T_frame_key of the last tracked frame
    RgbdFrame prev = key_frame;
    int misses = 0;
    for (int step = 1; step <= o.radius; ++step) {
      const int j = key + dir * step;
      if (j < 0 || j >= count) break;
      const RgbdFrame cur = frame(j);
      OdometryResult r = to_key.track(cur, T_prev_key);
      if (!r.success) {
        // Fallback: chain through the previous frame, then align to the keyframe from there.
        to_neighbour.set_reference(prev);
        const OdometryResult step_result = to_neighbour.track(cur);
        if (step_result.success) r = to_key.track(cur, step_result.T_cur_ref * T_prev_key);
      }
      if (!r.success) {
        ++out.failed;
        out.reasons.push_back("frame " + std::to_string(j) + ": " + describe(r, o.odometry));
        if (++misses >= 2) break;
        continue;
      }
      misses = 0;
      T_prev_key = r.T_cur_ref;
      prev = cur;
      out.frames.push_back({j, r.T_cur_ref.inverse(), r});
      if (r.valid_ratio < o.min_valid_ratio) break;  // too little overlap left
    }
  }
  std::sort(out.frames.begin(), out.frames.end(),
            [](const auto& a, const auto& b) { return a.index < b.index; });
  return out;
}

}  // namespace mvcnet::pose
