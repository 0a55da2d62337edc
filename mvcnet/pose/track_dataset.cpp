#include "mvcnet/pose/track_dataset.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <list>
#include <map>
#include <sstream>

#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/pose/trajectory_metrics.h"

namespace mvcnet::pose {
namespace fs = std::filesystem;
namespace {

// Frames decoded on demand, the most recent kept.
class FrameCache {
 public:
  FrameCache(const data::TumDataset& d) : d_(d) {}
  RgbdFrame get(int i) {
    auto it = map_.find(i);
    if (it != map_.end()) return it->second;
    const RgbdFrame frame = read_tum_frame(d_, size_t(i));
    map_[i] = frame;
    order_.push_back(i);
    if (order_.size() > 48) map_.erase(order_.front()), order_.pop_front();
    return frame;
  }

 private:
  const data::TumDataset& d_;
  std::map<int, RgbdFrame> map_;
  std::list<int> order_;
};

std::vector<int> keyframe_indices(const TrackDatasetOptions& o, const data::TumDataset& d) {
  std::vector<int> keys;
  if (o.keyframes_file.empty()) {
    for (int k = o.keyframe_every / 2; k < int(d.frames.size()); k += std::max(1, o.keyframe_every))
      keys.push_back(k);
    return keys;
  }
  std::ifstream f(o.keyframes_file);
  if (!f) throw std::runtime_error(o.keyframes_file + ": cannot open the keyframe list");
  std::string line;
  int number = 0;
  while (std::getline(f, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    double t;
    if (!(std::istringstream(line) >> t))
      throw std::runtime_error(o.keyframes_file + ":" + std::to_string(number) +
                               ": expected a timestamp first");
    int best = -1;
    for (int i = 0; i < int(d.frames.size()); ++i)
      if (best < 0 || std::abs(d.frames[i].rgb_time - t) < std::abs(d.frames[best].rgb_time - t))
        best = i;
    if (best < 0 || std::abs(d.frames[best].rgb_time - t) > 0.02)
      throw std::runtime_error(o.keyframes_file + ":" + std::to_string(number) +
                               ": no frame at timestamp " + data::format_timestamp(t));
    keys.push_back(best);
  }
  return keys;
}

}  // namespace

RgbdFrame read_tum_frame(const data::TumDataset& d, size_t i) {
  const auto& f = d.frames.at(i);
  RgbdFrame frame = RgbdFrame::from_bgr(
      io::read_color((fs::path(d.dir) / f.rgb).string()),
      io::read_depth((fs::path(d.dir) / f.depth).string(), d.depth_scale), d.camera);
  frame.time = f.rgb_time;
  frame.depth_delay = f.depth_time - f.rgb_time;
  return frame;
}

TrackDatasetSummary track_dataset(const TrackDatasetOptions& o) {
  const auto d = data::read_tum_dataset(o.dataset);
  if (d.frames.size() < 2)
    throw std::runtime_error(o.dataset + ": needs at least two associated frames");
  fs::create_directories(fs::path(o.out) / "sequences");
  FrameCache cache(d);
  TrackDatasetSummary s;
  s.frames = int(d.frames.size());

  // Frame-to-frame trajectory.
  Trajectory trajectory{{d.frames[0].rgb_time, geometry::Pose::Identity()}};
  DenseOdometry odo(o.tracker.odometry);
  geometry::Pose motion = geometry::Pose::Identity();
  io::Progress progress("mvcnet-track", s.frames - 1, "pairs", o.progress);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 1; i < s.frames; ++i) {
    odo.set_reference(cache.get(i - 1));
    const auto r = odo.track(cache.get(i), motion);
    if (r.success)
      motion = r.T_cur_ref;
    else
      ++s.odometry_failures;
    trajectory.push_back({d.frames[i].rgb_time, trajectory.back().second * motion.inverse()});
    progress.advance();
  }
  progress.finish();
  s.ms_per_pair = 1e3 *
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
                  (s.frames - 1);
  std::vector<std::pair<double, geometry::Pose>> traj(trajectory.begin(), trajectory.end());
  data::write_tum_trajectory((fs::path(o.out) / "trajectory.txt").string(), traj);

  // Keyframe sequences.
  std::vector<std::string> reasons;
  const auto keys = keyframe_indices(o, d);
  const std::string dataset_rel =
      fs::relative(fs::absolute(o.dataset), fs::absolute(fs::path(o.out) / "sequences")).string();
  io::Progress kprogress("keyframes", int64_t(keys.size()), "keyframes", o.progress);
  for (int k : keys) {
    const auto track = track_keyframe([&](int i) { return cache.get(i); }, s.frames, k, o.tracker);
    io::Sequence seq;
    seq.dataset = dataset_rel;
    seq.camera = d.camera;
    seq.depth_scale = d.depth_scale;
    const auto& kf = d.frames[k];
    seq.keyframe_timestamp = kf.rgb_time;
    seq.keyframe_rgb = kf.rgb;
    seq.keyframe_depth = kf.depth;
    const std::string label = "label/" + fs::path(kf.rgb).filename().string();
    seq.keyframe_labels = fs::is_regular_file(fs::path(d.dir) / label) ? label : "";
    for (const auto& tf : track.frames) {
      io::SequenceFrame f;
      f.timestamp = d.frames[tf.index].rgb_time;
      f.offset = tf.index - k;
      f.rgb = d.frames[tf.index].rgb;
      f.depth = d.frames[tf.index].depth;
      f.T_key_frame = tf.T_key_frame.matrix();
      f.quality = {"odometry", tf.result.valid_ratio, tf.result.error, tf.result.iterations};
      seq.frames.push_back(f);
    }
    io::write_sequence(
        (fs::path(o.out) / "sequences" / (data::format_timestamp(kf.rgb_time) + ".yaml")).string(),
        seq);
    s.tracked += int(track.frames.size());
    s.failed += track.failed;
    reasons.insert(reasons.end(), track.reasons.begin(), track.reasons.end());
    ++s.keyframes;
    kprogress.advance();
  }
  kprogress.finish();

  // io::Json escapes what it writes (a dataset path with a quote in it, say).
  io::write_text_atomically((fs::path(o.out) / "summary.json").string(),
                            io::Json::object()
                                    .set("dataset", o.dataset)
                                    .set("frames", int64_t(s.frames))
                                    .set("keyframes", int64_t(s.keyframes))
                                    .set("frames_tracked", int64_t(s.tracked))
                                    .set("frames_failed", int64_t(s.failed))
                                    .set("odometry_failures", int64_t(s.odometry_failures))
                                    .set("ms_per_frame_pair", s.ms_per_pair)
                                    .set("failures", reasons)
                                    .dump(2) +
                                "\n");

  if (!o.evaluate.empty()) {
    const auto truth = data::read_tum_trajectory(o.evaluate);
    const auto per_frame = relative_pose_error(traj, truth, 0, 1);
    const auto per_second = relative_pose_error(traj, truth, 1.0);
    const auto ate = absolute_trajectory_error(traj, truth);
    s.rpe_frame_t = per_frame.translation_rmse, s.rpe_frame_r_deg = per_frame.rotation_rmse_deg;
    s.rpe_second_t = per_second.translation_rmse, s.rpe_second_r_deg = per_second.rotation_rmse_deg;
    s.ate = ate.rmse;
    std::ostringstream e;
    e << "{\n  \"rpe_per_frame\": {\"translation_rmse_m\": " << per_frame.translation_rmse
      << ", \"rotation_rmse_deg\": " << per_frame.rotation_rmse_deg
      << ", \"pairs\": " << per_frame.pairs << "},\n"
      << "  \"rpe_per_second\": {\"translation_rmse_m\": " << per_second.translation_rmse
      << ", \"rotation_rmse_deg\": " << per_second.rotation_rmse_deg
      << ", \"pairs\": " << per_second.pairs << "},\n"
      << "  \"ate\": {\"rmse_m\": " << ate.rmse << ", \"matched\": " << ate.matched << "}\n}\n";
    io::write_text_atomically((fs::path(o.out) / "evaluation.json").string(), e.str());
    plot_trajectories(traj, truth, ate, (fs::path(o.out) / "trajectory.png").string());
  }
  return s;
}

}  // namespace mvcnet::pose
