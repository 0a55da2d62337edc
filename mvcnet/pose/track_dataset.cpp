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
#include "mvcnet/io/provenance.h"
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
  int number = 0, previous_line = 0;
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
    // One keyframe per frame, in time order: a repeat would be counted twice but give
    // one sequence file and one graph node.
    if (!keys.empty() && best <= keys.back())
      throw std::runtime_error(o.keyframes_file + ":" + std::to_string(number) + ": timestamp " +
                               data::format_timestamp(t) +
                               (best == keys.back()
                                    ? " is the frame of line " + std::to_string(previous_line) +
                                          " again (each keyframe is listed once)"
                                    : " comes before line " + std::to_string(previous_line) +
                                          "'s (keyframes are listed in time order)"));
    keys.push_back(best);
    previous_line = number;
  }
  if (keys.empty())
    throw std::runtime_error(o.keyframes_file +
                             ": lists no keyframe (lines whose first field is "
                             "a timestamp; '#' comments)");
  return keys;
}

}  // namespace

RgbdFrame read_tum_frame(const data::TumDataset& d, size_t i) {
  const auto& f = d.frames.at(i);
  const std::string rgb = (fs::path(d.dir) / f.rgb).string(),
                    depth = (fs::path(d.dir) / f.depth).string();
  RgbdFrame frame;
  try {
    frame =
        RgbdFrame::from_bgr(io::read_color(rgb), io::read_depth(depth, d.depth_scale), d.camera);
  } catch (const std::invalid_argument& e) {
    // Sizes that disagree with the camera (camera.yaml, or the intrinsics' default).
    throw std::runtime_error(rgb + " and " + depth + " (the frame at " +
                             data::format_timestamp(f.rgb_time) + ", camera from " +
                             d.intrinsics_source + "): " + e.what());
  }
  frame.time = f.rgb_time;
  frame.depth_delay = f.depth_time - f.rgb_time;
  return frame;
}

namespace {

TrajectoryScores score(const Trajectory& estimate, const Trajectory& truth,
                       const Trajectory& keyframes) {
  TrajectoryScores scores;
  const auto per_frame = relative_pose_error(estimate, truth, 0, 1);
  const auto per_second = relative_pose_error(estimate, truth, 1.0);
  scores.rpe_frame_t = per_frame.translation_rmse;
  scores.rpe_frame_r_deg = per_frame.rotation_rmse_deg;
  scores.rpe_second_t = per_second.translation_rmse;
  scores.rpe_second_r_deg = per_second.rotation_rmse_deg;
  scores.ate = absolute_trajectory_error(estimate, truth).rmse;
  scores.keyframe_ate =
      keyframes.size() >= 3 ? absolute_trajectory_error(keyframes, truth).rmse : 0;
  return scores;
}

io::Json scores_json(const Trajectory& estimate, const Trajectory& truth,
                     const Trajectory& keyframes) {
  const auto per_frame = relative_pose_error(estimate, truth, 0, 1);
  const auto per_second = relative_pose_error(estimate, truth, 1.0);
  const auto ate = absolute_trajectory_error(estimate, truth);
  auto rpe = [](const RpeResult& r) {
    return io::Json::object()
        .set("translation_rmse_m", r.translation_rmse)
        .set("rotation_rmse_deg", r.rotation_rmse_deg)
        .set("pairs", int64_t(r.pairs));
  };
  auto json =
      io::Json::object()
          .set("rpe_per_frame", rpe(per_frame))
          .set("rpe_per_second", rpe(per_second))
          .set("ate",
               io::Json::object().set("rmse_m", ate.rmse).set("matched", int64_t(ate.matched)));
  if (keyframes.size() >= 3) {
    const auto key_ate = absolute_trajectory_error(keyframes, truth);
    json.set(
        "keyframe_ate",
        io::Json::object().set("rmse_m", key_ate.rmse).set("matched", int64_t(key_ate.matched)));
  }
  return json;
}

io::Json pose_json(const geometry::Pose& T) {
  const auto tum = geometry::pose_to_tum(T);
  return io::Json(std::vector<double>(tum.begin(), tum.end()));
}

}  // namespace

TrackDatasetSummary track_dataset(const TrackDatasetOptions& o) {
  const auto d = data::read_tum_dataset(o.dataset, 0.02, o.camera_file);
  if (data::camera_assumed(d))
    spdlog::warn(
        "{}: no camera.yaml (and no --camera): assuming depth_scale {} (units per metre, TUM's) "
        "and fx {} fy {} cx {} cy {} at {}x{} ({}); a recording from another sensor (RealSense, "
        "Azure Kinect: usually 1000 units per metre) needs its own camera.yaml "
        "(docs/own_data.md)",
        o.dataset, d.depth_scale, d.camera.fx, d.camera.fy, d.camera.cx, d.camera.cy,
        d.camera.width, d.camera.height,
        d.intrinsics_source == "default" ? "the default" : "TUM " + d.intrinsics_source + "'s");
  if (d.frames.size() < 2)
    throw std::runtime_error(o.dataset +
                             ": needs at least two frames whose rgb.txt and depth.txt "
                             "entries pair up (within 0.02 s), found " +
                             std::to_string(d.frames.size()));
  if (!o.evaluate.empty()) {
    // A ground truth that matches no frame would score 0 mm, a perfect score: refused
    // before anything is tracked.
    Trajectory stamps;
    for (const auto& f : d.frames) stamps.push_back({f.rgb_time, geometry::Pose::Identity()});
    if (absolute_trajectory_error(stamps, data::read_tum_trajectory(o.evaluate)).matched < 2)
      throw std::runtime_error("--evaluate " + o.evaluate + ": its poses match fewer than 2 of " +
                               o.dataset + "'s " + std::to_string(d.frames.size()) +
                               " frame timestamps: another recording's ground truth?");
  }
  fs::create_directories(fs::path(o.out) / "sequences");
  FrameCache cache(d);
  TrackDatasetSummary s;
  s.frames = int(d.frames.size());

  // Frame-to-frame trajectory, with each pair's information for the graph's chained edges.
  std::vector<geometry::Pose> chained{geometry::Pose::Identity()};
  std::vector<Matrix6d> pair_information(d.frames.size(), Matrix6d::Zero());
  DenseOdometry odo(o.tracker.odometry);
  geometry::Pose motion = geometry::Pose::Identity();
  io::Progress progress("mvcnet-track", s.frames - 1, "pairs", o.progress);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 1; i < s.frames; ++i) {
    odo.set_reference(cache.get(i - 1));
    const auto r = odo.track(cache.get(i), motion);
    if (r.success) {
      motion = r.T_cur_ref;
      pair_information[i] = r.information;
    } else {
      ++s.odometry_failures;
    }
    chained.push_back(chained.back() * motion.inverse());
    progress.advance();
  }
  progress.finish();
  if (s.odometry_failures == s.frames - 1)
    throw std::runtime_error(o.dataset + ": not one of its " + std::to_string(s.frames - 1) +
                             " frame pairs could be tracked (no depth? the depth scale or the "
                             "camera wrong?); nothing written");
  s.ms_per_pair = 1e3 *
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
                  (s.frames - 1);
  auto timed = [&](const std::vector<geometry::Pose>& poses) {
    Trajectory trajectory;
    for (int i = 0; i < s.frames; ++i) trajectory.push_back({d.frames[i].rgb_time, poses[i]});
    return trajectory;
  };
  const Trajectory chained_trajectory = timed(chained);

  // The keyframe pose graph.
  const auto keys = keyframe_indices(o, d);
  KeyframeGraph graph;
  std::vector<geometry::Pose> optimised = chained;
  std::vector<int> graph_keys = keys;
  std::sort(graph_keys.begin(), graph_keys.end());
  graph_keys.erase(std::unique(graph_keys.begin(), graph_keys.end()), graph_keys.end());
  std::vector<geometry::Pose> T_world_key;
  for (const int k : graph_keys) T_world_key.push_back(chained[k]);
  // What pose_graph.json and summary.json say about the graph: "disabled", how the
  // optimisation ended, or the error that left the chain in place.
  std::string graph_status = "disabled";
  bool graph_built = false;
  if (o.tracker.graph.enabled) {
    const auto g0 = std::chrono::steady_clock::now();
    std::vector<double> times;
    for (const auto& f : d.frames) times.push_back(f.rgb_time);
    try {
      graph = build_keyframe_graph([&](int i) { return cache.get(i); }, keys, times, chained,
                                   pair_information, o.tracker.graph, o.tracker.odometry);
      graph_built = true;
    } catch (const std::invalid_argument& e) {
      // A graph that cannot be built (an edge the optimiser refuses) costs the graph, not
      // the tracking: the chain is kept and the reason recorded.
      graph_status = std::string("error: ") + e.what();
      spdlog::warn(
          "{}: the keyframe pose graph was not optimised ({}); the chained odometry "
          "is kept",
          o.dataset, e.what());
    }
    s.graph_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count();
  }
  if (graph_built) {
    graph_status = to_string(graph.result.termination);
    if (graph.result.termination == PoseGraphTermination::kFailed)
      spdlog::warn("{}: the pose graph's optimisation failed ({}); the chained poses are kept",
                   o.dataset, graph.result.report);
    s.graph = true;
    s.graph_termination = graph.result.termination;
    s.loop_candidates = graph.loop_candidates;
    for (const auto& e : graph.edges)
      (e.source == EdgeSource::kAligned   ? s.aligned_edges
       : e.source == EdgeSource::kChained ? s.chained_edges
                                          : s.loop_edges) += 1;
    T_world_key = graph.result.T_world_key;
    optimised = apply_keyframe_poses(chained, graph.keyframes, T_world_key);
    spdlog::info(
        "pose graph: {} keyframes, {} aligned + {} chained + {} loop edges ({} loop "
        "alignments tried), {} after {} iterations, cost {:.4g} -> {:.4g}, {:.1f} s",
        graph.keyframes.size(), s.aligned_edges, s.chained_edges, s.loop_edges, s.loop_candidates,
        to_string(graph.result.termination), graph.result.iterations, graph.result.initial_cost,
        graph.result.final_cost, s.graph_seconds);
  }
  const Trajectory trajectory = timed(optimised);
  data::write_tum_trajectory((fs::path(o.out) / "trajectory_chained.txt").string(),
                             chained_trajectory);
  data::write_tum_trajectory((fs::path(o.out) / "trajectory.txt").string(), trajectory);
  {
    auto keyframes_json = io::Json::array();
    for (size_t k = 0; k < graph_keys.size(); ++k)
      keyframes_json.push(
          io::Json::object()
              .set("frame", int64_t(graph_keys[k]))
              .set("timestamp", data::format_timestamp(d.frames[graph_keys[k]].rgb_time))
              .set("T_world_key_chained", pose_json(chained[graph_keys[k]]))
              .set("T_world_key", pose_json(T_world_key[k])));
    auto edges_json = io::Json::array();
    for (size_t e = 0; e < graph.edges.size(); ++e) {
      const auto& edge = graph.edges[e];
      edges_json.push(io::Json::object()
                          .set("reference", int64_t(edge.edge.reference))
                          .set("current", int64_t(edge.edge.current))
                          .set("reference_frame", int64_t(graph.keyframes[edge.edge.reference]))
                          .set("current_frame", int64_t(graph.keyframes[edge.edge.current]))
                          .set("source", to_string(edge.source))
                          .set("valid_ratio", edge.valid_ratio)
                          .set("cost", graph.result.edge_costs.at(e)));
    }
    io::write_text_atomically(
        (fs::path(o.out) / "pose_graph.json").string(),
        io::Json::object()
                .set("enabled", o.tracker.graph.enabled)
                .set("pose_format", "tx ty tz qx qy qz qw (camera to world)")
                .set("edge_indices", "positions in 'keyframes' (their frames: *_frame)")
                .set("termination", graph_status)
                .set("report", graph.result.report)
                .set("iterations", int64_t(graph.result.iterations))
                .set("initial_cost", graph.result.initial_cost)
                .set("final_cost", graph.result.final_cost)
                .set("loop_candidates", int64_t(graph.loop_candidates))
                .set("loops_rejected", int64_t(graph.loops_rejected))
                .set("seconds", s.graph_seconds)
                .set("keyframes", keyframes_json)
                .set("edges", edges_json)
                .dump(2) +
            "\n");
  }

  // Keyframe sequences.
  std::vector<std::string> reasons;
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
    const size_t key_position =
        std::lower_bound(graph_keys.begin(), graph_keys.end(), k) - graph_keys.begin();
    seq.T_world_key = T_world_key.at(key_position).matrix();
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

  auto summary = io::Json::object()
                     .set("provenance", io::provenance_json())
                     .set("dataset", o.dataset)
                     .set("camera", io::Json::object()
                                        .set("fx", d.camera.fx)
                                        .set("fy", d.camera.fy)
                                        .set("cx", d.camera.cx)
                                        .set("cy", d.camera.cy)
                                        .set("width", d.camera.width)
                                        .set("height", d.camera.height)
                                        .set("depth_scale", d.depth_scale)
                                        .set("source", d.intrinsics_source)
                                        .set("assumed", data::camera_assumed(d)))
                     .set("frames", int64_t(s.frames))
                     .set("keyframes", int64_t(s.keyframes))
                     .set("frames_tracked", int64_t(s.tracked))
                     .set("frames_failed", int64_t(s.failed))
                     .set("odometry_failures", int64_t(s.odometry_failures))
                     .set("ms_per_frame_pair", s.ms_per_pair)
                     .set("objective", to_string(o.tracker.odometry.objective))
                     .set("pose_graph", io::Json::object()
                                            .set("enabled", s.graph)
                                            .set("aligned_edges", int64_t(s.aligned_edges))
                                            .set("chained_edges", int64_t(s.chained_edges))
                                            .set("loop_edges", int64_t(s.loop_edges))
                                            .set("termination", graph_status)
                                            .set("seconds", s.graph_seconds))
                     .set("failures", reasons);
  // io::Json escapes what it writes (a dataset path with a quote in it, say).
  io::write_text_atomically((fs::path(o.out) / "summary.json").string(), summary.dump(2) + "\n");

  if (!o.evaluate.empty()) {
    const auto truth = data::read_tum_trajectory(o.evaluate);
    Trajectory chained_keys, optimised_keys;
    for (size_t k = 0; k < graph_keys.size(); ++k) {
      chained_keys.push_back(chained_trajectory[graph_keys[k]]);
      optimised_keys.push_back({d.frames[graph_keys[k]].rgb_time, T_world_key[k]});
    }
    s.chained = score(chained_trajectory, truth, chained_keys);
    s.optimised = score(trajectory, truth, optimised_keys);
    auto evaluation = io::Json::object()
                          .set("trajectory", s.graph ? "graph" : "chained")
                          .set("chained", scores_json(chained_trajectory, truth, chained_keys));
    if (s.graph) evaluation.set("graph", scores_json(trajectory, truth, optimised_keys));
    io::write_text_atomically((fs::path(o.out) / "evaluation.json").string(),
                              evaluation.dump(2) + "\n");
    plot_trajectories(trajectory, truth, absolute_trajectory_error(trajectory, truth),
                      (fs::path(o.out) / "trajectory.png").string());
  }
  return s;
}

}  // namespace mvcnet::pose
