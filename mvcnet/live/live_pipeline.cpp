#include "mvcnet/live/live_pipeline.h"

#include <omp.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <deque>
#include <filesystem>
#include <map>
#include <set>
#include <thread>
#include <variant>

#include "mvcnet/data/image_tensor.h"
#include "mvcnet/fusion/keyframe_outputs.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/ply.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/live/bounded_queue.h"
#include "mvcnet/live/keyframe_fusion.h"
#include "mvcnet/map/render_map.h"
#include "mvcnet/map/semantic_volume.h"
#include "mvcnet/model/device.h"
#include "mvcnet/pose/dense_odometry.h"
#include "mvcnet/pose/keyframe_tracker.h"

namespace mvcnet::live {
namespace fs = std::filesystem;
namespace {

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// A tracked frame, shared by the stages that need it (read-only once tracked).
struct Tracked {
  StreamFrame frame;
  pose::RgbdFrame rgbd;
  geometry::Pose T_world = geometry::Pose::Identity();  // chained frame to frame
  pose::OdometryResult pair;                            // to the previous frame
  bool keyframe = false;
};
using TrackedPtr = std::shared_ptr<const Tracked>;

// What fusion keeps of a frame that is not a keyframe (its images stay with the stages
// that need them): a few hundred bytes.
struct FrameInfo {
  int index = 0;
  data::TumFrame entry;
  geometry::Pose T_world = geometry::Pose::Identity();
  io::TrackingQuality quality;
};
struct FrameEvent {
  FrameInfo info;
  TrackedPtr keyframe;  // the whole frame, for a keyframe only (its depth goes to the map)
};
struct ScoresEvent {
  int index;
  ViewScores scores;
};
struct SkipEvent {
  int index;
};
struct PosesEvent {
  int keyframe;
  pose::KeyframeTrack track;
  std::vector<data::TumFrame> entries;  // of track.frames, in their order
};
using Event = std::variant<FrameEvent, ScoresEvent, SkipEvent, PosesEvent>;

struct Window {  // a keyframe and the frames within the radius of it (view_poses aligned)
  int keyframe;
  std::vector<TrackedPtr> frames;  // consecutive indices, from frames.front()->frame.index
  int count;                       // frames tracked so far (track_keyframe's bound)
};

// Keyframe rule of mvcnet-track (--keyframe-every K): frames K/2, K/2 + K, ...
bool is_keyframe(int i, int K) { return i >= K / 2 && (i - K / 2) % K == 0; }
// The first keyframe at or after frame i.
int next_keyframe(int i, int K) {
  if (i <= K / 2) return K / 2;
  const int64_t m = (int64_t(i) - K / 2 + K - 1) / K;
  return int(std::min<int64_t>(INT32_MAX, K / 2 + m * K));
}
// Whether frame i is within `radius` of some keyframe (so its labels are wanted).
bool in_some_window(int i, int K, int radius) {
  if (is_keyframe(i, K)) return true;
  const int below = i < K / 2 ? -1 : K / 2 + (i - K / 2) / K * K;
  if (below >= 0 && i - below <= radius) return true;
  const int above = below < 0 ? K / 2 : below + K;
  return above - i <= radius;
}

// Sets this thread's OpenMP team (each stage its own; ATen's first parallel_for would
// otherwise reset it to its default).
void set_stage_threads(int n) {
  at::init_num_threads();
  omp_set_num_threads(std::max(1, n));
}

io::TrackingQuality quality_of(const pose::OdometryResult& r) {
  return {"odometry", r.valid_ratio, r.error, r.iterations};
}

}  // namespace

namespace {

// The fusion + map stage: owns the volume, the open keyframes and the scores they wait for.
class Mapper {
 public:
  Mapper(const LiveOptions& o, const model::Predictor& predictor, const data::TumDataset& d,
         LiveSummary& s)
      : o_(o),
        info_(predictor.info()),
        device_(predictor.device()),
        d_(d),
        s_(s),
        volume_(o.map.volume, int(predictor.info().class_names.size())),
        radius_(o.tracker.radius),
        last_snapshot_(Clock::now()) {
    const auto c = d.camera.resized(info_.width, info_.height);
    K_model_ = model::to_device(
        torch::tensor({c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0}, torch::kFloat)
            .view({3, 3}),
        device_);
    fs::create_directories(fs::path(o.out) / "sequences");
    fusion::create_output_folders((fs::path(o.out) / "fused").string(), true);
    dataset_rel_ =
        fs::relative(fs::absolute(d.dir), fs::absolute(fs::path(o.out) / "sequences")).string();
  }

  void handle(Event& e) {
    if (auto* f = std::get_if<FrameEvent>(&e)) on_frame(f->info, f->keyframe);
    if (auto* sc = std::get_if<ScoresEvent>(&e)) status_[sc->index] = std::move(sc->scores);
    if (auto* sk = std::get_if<SkipEvent>(&e)) status_[sk->index] = std::nullopt;
    if (auto* p = std::get_if<PosesEvent>(&e)) on_poses(*p);
    advance();
    maybe_snapshot();
  }

  // The stream has ended: every window is closed with what was tracked.
  void finish() {
    for (auto& k : open_)
      if (!k.fusion.has_final_views() && o_.view_poses == ViewPoses::kChained)
        k.fusion.views_final();
    advance();
    if (!open_.empty())
      throw std::logic_error("mvcnet-live: keyframe " +
                             std::to_string(open_.front().fusion.keyframe()) +
                             " still waits for its views at the end of the stream");
  }

  void write_final_outputs() {
    const fs::path out(o_.out);
    volume_.save((out / "volume.mvcmap").string(), info_.class_names, integrated_);
    const auto stats = volume_.statistics();
    s_.map_bytes = stats.tsdf_bytes + stats.label_bytes;
    if (s_.keyframes == 0) return;
    const io::LabelledMesh mesh = volume_.extract_mesh();
    const io::LabelledMesh points = volume_.extract_points();
    s_.vertices = int64_t(mesh.positions.size());
    io::write_ply((out / "points.ply").string(), points);
    write_mesh_and_picture(mesh);
  }

  // mvcnet-fuse's summary.json for fused/ (mvcnet-map and mvcnet-eval read it).
  void write_fused_summary(const model::Predictor& predictor) const {
    io::Json files = io::Json::object();
    for (const auto& [name, file] : sequence_files_) files.set(name, file);
    io::write_text_atomically(
        (fs::path(o_.out) / "fused" / "summary.json").string(),
        io::Json::object()
                .set("provenance", io::provenance_json())
                .set("tool", "mvcnet-live")
                .set("processes", int64_t(1))
                .set("keyframes", int64_t(sequence_files_.size()))
                .set("labelled_keyframes", labelled_keyframes_)
                .set("classes", info_.class_names)
                .set("views_per_keyframe", sequence_files_.empty()
                                               ? 0.0
                                               : double(s_.views_fused) / sequence_files_.size())
                .set("model_kind", predictor.kind())
                .set("graph", model::to_string(predictor.graph()))
                .set("variant", info_.variant)
                .set("width", info_.width)
                .set("height", info_.height)
                .set("sequence_files", files)
                .dump(2) +
            "\n");
  }

 private:
  struct OpenKeyframe {
    TrackedPtr frame;
    KeyframeFusion fusion;
  };

  void on_frame(const FrameInfo& info, const TrackedPtr& f) {
    const int i = info.index;
    last_tracked_ = i;
    frames_[i] = info;
    if (f) {
      const auto t0 = Clock::now();
      const map::MapView view{f->frame.depth, d_.camera, Eigen::Isometry3d(f->T_world.matrix())};
      const std::string where = (fs::path(d_.dir) / f->frame.entry.depth).string();
      volume_.integrate_depth(view, where);
      s_.integrate_depth.add(ms_since(t0));
      s_.depth_in_map.add(ms_since(f->frame.arrival));
      ++s_.keyframes;
      ++keyframes_since_snapshot_;
      integrated_.push_back(name_of(*f));
      up_sum_ += f->T_world.linear() * Eigen::Vector3d(0, -1, 0);  // cameras are held upright
      eye_sum_ += f->T_world.translation();
      // The warp's occlusion test takes the network's input depth (mvcnet-fuse's).
      const at::Tensor key_depth =
          model::to_device(data::depth_tensor(data::resize_nearest(f->frame.depth, int(info_.width),
                                                                   int(info_.height)))
                               .unsqueeze(0),
                           device_);
      open_.push_back({f, KeyframeFusion(i, std::max(0, i - radius_), key_depth, K_model_,
                                         info_.occlusion_tol, o_.fuse_batch)});
      if (o_.view_poses == ViewPoses::kChained)  // the views before it, already tracked
        for (int j = std::max(0, i - radius_); j < i; ++j) add_chained_view(open_.back(), j);
    }
    if (o_.view_poses == ViewPoses::kChained)
      for (auto& k : open_) {
        const int key = k.fusion.keyframe();
        if (i > key && i <= key + radius_) add_chained_view(k, i);
        if (i >= key + radius_ && !k.fusion.has_final_views()) k.fusion.views_final();
      }
  }

  void add_chained_view(OpenKeyframe& k, int j) {
    const auto it = frames_.find(j);
    if (it == frames_.end()) return;
    const FrameInfo& f = it->second;
    io::SequenceFrame v;
    v.timestamp = f.entry.rgb_time;
    v.offset = j - k.fusion.keyframe();
    v.rgb = f.entry.rgb;
    v.depth = f.entry.depth;
    v.T_key_frame = (k.frame->T_world.inverse() * f.T_world).matrix();
    v.quality = f.quality;
    k.fusion.add_view(v);
  }

  void on_poses(const PosesEvent& p) {
    for (auto& k : open_) {
      if (k.fusion.keyframe() != p.keyframe) continue;
      for (size_t n = 0; n < p.track.frames.size(); ++n) {
        const auto& tf = p.track.frames[n];
        const data::TumFrame& entry = p.entries.at(n);
        io::SequenceFrame v;
        v.timestamp = entry.rgb_time;
        v.offset = tf.index - p.keyframe;
        v.rgb = entry.rgb;
        v.depth = entry.depth;
        v.T_key_frame = tf.T_key_frame.matrix();
        v.quality = quality_of(tf.result);
        k.fusion.add_view(v);
      }
      k.fusion.views_final();
    }
  }

  // io::keyframe_name of its sequence file, as mvcnet-fuse and mvcnet-map name it.
  std::string name_of(const Tracked& f) const {
    io::Sequence seq;
    seq.keyframe_timestamp = f.frame.entry.rgb_time;
    return io::keyframe_name(sequence_file(f).string(), seq);
  }
  fs::path sequence_file(const Tracked& f) const {
    return fs::path(o_.out) / "sequences" /
           (data::format_timestamp(f.frame.entry.rgb_time) + ".yaml");
  }

  void advance() {
    const ScoresLookup lookup = [&](int index) -> std::pair<ViewStatus, const ViewScores*> {
      const auto it = status_.find(index);
      if (it == status_.end()) return {ViewStatus::kUnknown, nullptr};
      if (!it->second) return {ViewStatus::kSkipped, nullptr};
      return {ViewStatus::kReady, &*it->second};
    };
    // Chunks of every open keyframe; labels into the map in keyframe order.
    std::vector<bool> done;
    for (auto& k : open_) {
      const auto t0 = Clock::now();
      const size_t before = k.fusion.fused_views().size();
      done.push_back(k.fusion.advance(lookup));
      // A call that warped a chunk or finished the keyframe (most calls find nothing new).
      if (done.back() || k.fusion.fused_views().size() != before) s_.fuse.add(ms_since(t0));
    }
    size_t n = 0;
    while (n < open_.size() && done[n]) complete(open_[n++]);
    open_.erase(open_.begin(), open_.begin() + long(n));
    prune();
  }

  void complete(OpenKeyframe& k) {
    const Tracked& f = *k.frame;
    if (!k.fusion.labelled()) {
      ++s_.keyframes_unlabelled;
      return;
    }
    s_.views_skipped += k.fusion.skipped_views();
    const at::Tensor probabilities = k.fusion.fused_scores()[0].softmax(0).contiguous().cpu();
    const auto t0 = Clock::now();
    const map::MapView view{f.frame.depth,
                            d_.camera,
                            Eigen::Isometry3d(f.T_world.matrix()),
                            probabilities.data_ptr<float>(),
                            probabilities.size(1),
                            probabilities.size(2)};
    volume_.integrate_labels(view, (fs::path(d_.dir) / f.frame.entry.depth).string());
    s_.integrate_labels.add(ms_since(t0));
    s_.labels_in_map.add(ms_since(f.frame.arrival));
    ++s_.keyframes_labelled;
    s_.views_fused += int(k.fusion.fused_views().size());

    // What mvcnet-track and mvcnet-fuse would have written for it.
    io::Sequence seq;
    seq.dataset = dataset_rel_;
    seq.camera = d_.camera;
    seq.depth_scale = d_.depth_scale;
    seq.keyframe_timestamp = f.frame.entry.rgb_time;
    seq.keyframe_rgb = f.frame.entry.rgb;
    seq.keyframe_depth = f.frame.entry.depth;
    const std::string label = "label/" + fs::path(f.frame.entry.rgb).filename().string();
    seq.keyframe_labels = fs::is_regular_file(fs::path(d_.dir) / label) ? label : "";
    seq.T_world_key = f.T_world.matrix();
    seq.frames = k.fusion.fused_views();
    const fs::path file = sequence_file(f);
    io::write_sequence(file.string(), seq);
    const std::string name = name_of(f);
    at::Tensor labels;
    if (!seq.keyframe_labels.empty()) {
      labels = data::label_tensor(
          data::resize_nearest(io::read_labels((fs::path(d_.dir) / label).string()),
                               int(info_.width), int(info_.height)));
      ++labelled_keyframes_;
    }
    fusion::write_keyframe_outputs((fs::path(o_.out) / "fused").string(), name,
                                   k.fusion.single_scores().cpu(), k.fusion.fused_scores().cpu(),
                                   labels, true);
    sequence_files_[name] = fs::absolute(file).string();
  }

  // Scores and frames no open or future keyframe can still use.
  void prune() {
    const int K = o_.keyframe_every;
    const int next_key = next_keyframe(last_tracked_ + 1, K);
    // Frames: the next keyframe's earlier views (chained poses); the open keyframes hold
    // what they need of theirs. Scores: what an open keyframe may still ask for.
    const int frames_from = int(std::min<int64_t>(int64_t(next_key) - radius_, last_tracked_));
    int scores_from = frames_from;
    std::set<int> pending_keys;  // open keyframes whose own scores are not in yet
    for (const auto& k : open_) {
      scores_from = std::min(scores_from, k.fusion.lowest_needed());
      if (k.fusion.key_pending()) pending_keys.insert(k.fusion.keyframe());
    }
    for (auto it = status_.begin(); it != status_.end() && it->first < scores_from;)
      it = pending_keys.count(it->first) ? std::next(it) : status_.erase(it);
    frames_.erase(frames_.begin(), frames_.lower_bound(frames_from));
    size_t held = 0;  // segmented frames (a skipped one's entry holds no scores)
    for (const auto& [index, scores] : status_) held += scores.has_value();
    s_.peak_held_scores = std::max(s_.peak_held_scores, held);
    s_.peak_held_frames = std::max(s_.peak_held_frames, frames_.size());
  }

  void maybe_snapshot() {
    if (s_.keyframes == 0 || keyframes_since_snapshot_ == 0) return;
    const bool by_time =
        o_.snapshot_seconds > 0 &&
        std::chrono::duration<double>(Clock::now() - last_snapshot_).count() >= o_.snapshot_seconds;
    const bool by_count =
        o_.snapshot_keyframes > 0 && keyframes_since_snapshot_ >= o_.snapshot_keyframes;
    if (!by_time && !by_count) return;
    const io::LabelledMesh mesh = volume_.extract_mesh();
    if (!mesh.triangles.empty()) {
      write_mesh_and_picture(mesh);
      ++s_.snapshots;
    }
    last_snapshot_ = Clock::now();
    keyframes_since_snapshot_ = 0;
  }

  void write_mesh_and_picture(const io::LabelledMesh& mesh) const {
    const fs::path out(o_.out);
    io::write_ply((out / "map.ply").string(), mesh);
    if (mesh.triangles.empty()) return;
    const Eigen::Vector3d up = up_sum_.norm() > 0 ? up_sum_.normalized() : Eigen::Vector3d::UnitZ();
    io::write_png((out / "map.png").string(),
                  map::render_map(mesh, up, eye_sum_ / double(s_.keyframes), info_.class_names,
                                  o_.map.render, (out / "map.png").string()));
  }

  const LiveOptions& o_;
  const model::ModelInfo& info_;
  torch::Device device_;
  const data::TumDataset& d_;
  LiveSummary& s_;
  map::SemanticVolume volume_;
  int radius_;
  at::Tensor K_model_;
  std::string dataset_rel_;
  std::deque<OpenKeyframe> open_;
  std::map<int, std::optional<ViewScores>> status_;  // nullopt: skipped
  std::map<int, FrameInfo> frames_;
  int last_tracked_ = -1;
  std::vector<std::string> integrated_;
  std::map<std::string, std::string> sequence_files_;
  int64_t labelled_keyframes_ = 0;
  Eigen::Vector3d up_sum_ = Eigen::Vector3d::Zero(), eye_sum_ = Eigen::Vector3d::Zero();
  Clock::time_point last_snapshot_;
  int keyframes_since_snapshot_ = 0;
};

// The first exception of any stage, rethrown by run_live once every thread has stopped.
class Failure {
 public:
  void set(std::exception_ptr e) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = e;
    failed_ = true;
  }
  bool failed() const { return failed_; }
  void rethrow() {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::mutex mutex_;
  std::exception_ptr error_;
  std::atomic<bool> failed_{false};
};

io::Json stage_json(const LatencyStats& s) { return s.json(); }

}  // namespace

std::unique_ptr<LiveSummary> run_live(const LiveOptions& o, model::Predictor& predictor,
                                      const std::atomic<bool>& stop) {
  if (o.keyframe_every < 1) throw std::invalid_argument("--keyframe-every must be at least 1");
  if (!std::isfinite(o.source.rate) || o.source.rate < 0 ||
      (o.source.rate > 0 && o.source.rate < 1e-3))
    throw std::invalid_argument("--rate must be 0 (as fast as possible) or from 0.001 up");
  if (!(o.source.idle_timeout >= 0 && o.source.idle_timeout <= 1e9))
    throw std::invalid_argument("--idle-timeout must be a number of seconds from 0 to 1e9");
  if (!(o.snapshot_seconds >= 0 && o.snapshot_seconds <= 1e9))
    throw std::invalid_argument("--snapshot-every must be a number of seconds from 0 to 1e9");
  auto summary = std::make_unique<LiveSummary>();
  LiveSummary& s = *summary;
  std::atomic<bool> halt{false};  // a stage failed: the others stop too
  // The source stops on the caller's stop or a failure.
  std::atomic<bool> source_stop{false};
  FrameSource source(o.source, source_stop);
  const data::TumDataset& d = source.dataset();
  if (data::camera_assumed(d))
    spdlog::warn(
        "{}: no camera.yaml (and no --camera): assuming TUM's depth scale and intrinsics "
        "(docs/own_data.md)",
        o.source.folder);
  const bool det = o.deterministic;
  const auto& info = predictor.info();
  // mvcnet-map's rule for the probabilities it integrates: the camera's aspect ratio to
  // within a pixel of rounding (each depth pixel takes the probabilities covering it).
  if (std::abs(double(info.height) * d.camera.width - double(info.width) * d.camera.height) >
      double(std::max(d.camera.width, d.camera.height)))
    throw std::runtime_error(o.model + ": the model predicts at " + std::to_string(info.width) +
                             "x" + std::to_string(info.height) + ", not the aspect ratio of " +
                             o.source.folder + "'s camera (" + std::to_string(d.camera.width) +
                             "x" + std::to_string(d.camera.height) + ", from " +
                             d.intrinsics_source + "): export one at its aspect");
  if (!o.source.follow && int64_t(d.frames.size()) <= o.keyframe_every / 2)
    throw std::runtime_error(o.source.folder + ": " + std::to_string(d.frames.size()) +
                             " frames, and the first keyframe is frame " +
                             std::to_string(o.keyframe_every / 2) + " (--keyframe-every " +
                             std::to_string(o.keyframe_every) +
                             "): nothing would be mapped; use a smaller --keyframe-every");
  // The output folder is claimed (an earlier run's outputs replaced) only now that the
  // stream and the model are known to fit.
  const auto lock = io::claim_output_folder(o.out, "--out", "mvcnet-live", o.inputs);
  const torch::Device device = predictor.device();

  BoundedQueue<StreamFrame> frames(size_t(o.frame_queue));
  BoundedQueue<TrackedPtr> to_segment(size_t(det ? std::max(o.segment_queue, 1) : o.segment_queue));
  BoundedQueue<Window> windows(2);
  BoundedQueue<Event> events(size_t(o.map_queue));
  Failure failure;
  Mapper mapper(o, predictor, d, s);
  std::atomic<int> tracked{0}, segmented{0}, skipped_frames{0}, keyframes_tracked{0};
  std::atomic<double> streamed{0};  // seconds of the stream tracked (the progress line's)
  std::atomic<bool> tracking_done{false};
  Clock::time_point first_arrival{}, last_tracked_at{};
  double first_time = 0, last_time = 0;
  std::vector<std::pair<double, geometry::Pose>> trajectory;

  auto guard = [&](auto&& body) {
    return [&, body]() mutable {
      try {
        body();
      } catch (...) {
        failure.set(std::current_exception());
        halt = true;
        source_stop = true;
        frames.close();
        to_segment.close();
        windows.close();
        events.close();
      }
    };
  };

  std::thread source_thread(guard([&] {
    while (!halt) {
      if (stop) source_stop = true;
      auto f = source.next();
      if (!f) break;
      if (!frames.push(std::move(*f))) break;
    }
    s.cut = !source.exhausted();
    frames.close();
  }));

  std::thread tracking_thread(guard([&] {
    set_stage_threads(o.threads);
    pose::DenseOdometry odo(o.tracker.odometry);
    geometry::Pose motion = geometry::Pose::Identity(), T_world = geometry::Pose::Identity();
    std::deque<TrackedPtr> recent;  // the last 2R + 1 frames (view_poses aligned)
    TrackedPtr previous;
    const int K = o.keyframe_every, R = o.tracker.radius;
    std::vector<int> pending_windows;  // keyframes whose windows are not yet sent
    auto send_window = [&](int key, int count) {
      Window w{key, {}, count};
      for (const auto& f : recent)
        if (std::abs(f->frame.index - key) <= R) w.frames.push_back(f);
      windows.push(std::move(w));
    };
    while (auto next = frames.pop()) {
      const auto t0 = Clock::now();
      auto t = std::make_shared<Tracked>();
      t->frame = std::move(*next);
      const int i = t->frame.index;
      try {
        t->rgbd = pose::RgbdFrame::from_bgr(t->frame.bgr, t->frame.depth, d.camera);
      } catch (const std::invalid_argument& e) {
        // Sizes that disagree with the camera (camera.yaml, or the intrinsics' default).
        throw std::runtime_error((fs::path(d.dir) / t->frame.entry.rgb).string() + " and " +
                                 (fs::path(d.dir) / t->frame.entry.depth).string() +
                                 " (camera from " + d.intrinsics_source + "): " + e.what());
      }
      t->rgbd.time = t->frame.entry.rgb_time;
      t->rgbd.depth_delay = t->frame.entry.depth_time - t->frame.entry.rgb_time;
      if (previous) {
        odo.set_reference(previous->rgbd);
        t->pair = odo.track(t->rgbd, motion);
        if (t->pair.success)
          motion = t->pair.T_cur_ref;
        else
          ++s.odometry_failures;
        T_world = T_world * motion.inverse();
      }
      t->T_world = T_world;
      t->keyframe = is_keyframe(i, K);
      s.track.add(ms_since(t0));
      trajectory.push_back({t->frame.entry.rgb_time, T_world});
      if (i == 0) first_arrival = t->frame.arrival, first_time = t->frame.entry.rgb_time;
      last_time = t->frame.entry.rgb_time;
      last_tracked_at = Clock::now();
      s.arrival_to_tracked.add(ms_since(t->frame.arrival));
      streamed = last_time - first_time;
      keyframes_tracked += t->keyframe;
      TrackedPtr frame = t;
      previous = frame;
      FrameInfo info{i, frame->frame.entry, frame->T_world, quality_of(frame->pair)};
      if (!events.push(FrameEvent{std::move(info), frame->keyframe ? frame : nullptr})) break;
      ++tracked;
      if (in_some_window(i, K, R)) {
        TrackedPtr item = frame;
        bool queued = det ? to_segment.push(item) : to_segment.try_push(item);
        // The segmenter may have taken one meanwhile: try again before displacing a frame.
        if (!queued && frame->keyframe) queued = to_segment.try_push(item);
        if (!queued && frame->keyframe) {
          // A keyframe takes the place of the newest frame that is not one.
          if (auto evicted =
                  to_segment.take_newest_if([](const TrackedPtr& q) { return !q->keyframe; })) {
            events.push(SkipEvent{(*evicted)->frame.index});
            ++skipped_frames;
            queued = to_segment.try_push(item);
          }
        }
        if (!queued) {
          events.push(SkipEvent{i});
          ++skipped_frames;
        }
      }
      if (o.view_poses == ViewPoses::kAligned) {
        recent.push_back(frame);
        while (int(recent.size()) > 2 * R + 1) recent.pop_front();
        if (frame->keyframe) pending_windows.push_back(i);
        while (!pending_windows.empty() && i >= pending_windows.front() + R) {
          send_window(pending_windows.front(), i + 1);
          pending_windows.erase(pending_windows.begin());
        }
      }
    }
    for (const int key : pending_windows) send_window(key, tracked.load());
    tracking_done = true;
    to_segment.close();
    windows.close();
  }));

  std::thread align_thread(guard([&] {
    if (o.view_poses != ViewPoses::kAligned) return;
    set_stage_threads(o.threads);
    while (auto w = windows.pop()) {
      const auto t0 = Clock::now();
      const int first = w->frames.front()->frame.index;
      auto track =
          pose::track_keyframe([&](int i) { return w->frames.at(size_t(i - first))->rgbd; },
                               w->count, w->keyframe, o.tracker);
      s.align.add(ms_since(t0));
      std::vector<data::TumFrame> entries;
      for (const auto& tf : track.frames)
        entries.push_back(w->frames.at(size_t(tf.index - first))->frame.entry);
      if (!events.push(PosesEvent{w->keyframe, std::move(track), std::move(entries)})) break;
    }
  }));

  std::thread segment_thread(guard([&] {
    set_stage_threads(o.threads);
    torch::NoGradGuard no_grad;
    while (auto item = to_segment.pop()) {
      const auto t0 = Clock::now();
      const Tracked& f = **item;
      const auto rgb = model::to_device(
          data::rgb_tensor(data::resize_color(f.frame.bgr, int(info.width), int(info.height)))
              .unsqueeze(0),
          device);
      const auto depth = model::to_device(
          data::depth_tensor(data::resize_nearest(f.frame.depth, int(info.width), int(info.height)))
              .unsqueeze(0),
          device);
      if (o.segment_delay_ms > 0)
        std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(o.segment_delay_ms));
      ViewScores v{predictor.scores(rgb, depth), depth};
      s.segment.add(ms_since(t0));
      ++segmented;
      if (!events.push(ScoresEvent{f.frame.index, std::move(v)})) break;
    }
  }));

  std::thread map_thread(guard([&] {
    set_stage_threads(o.threads);
    while (auto e = events.pop()) mapper.handle(*e);
  }));

  // Progress lines while the stream runs.
  const auto t_start = Clock::now();
  auto last_line = t_start;
  while (!tracking_done && !failure.failed()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (stop) source_stop = true;
    if (o.progress_seconds > 0 &&
        std::chrono::duration<double>(Clock::now() - last_line).count() >= o.progress_seconds) {
      last_line = Clock::now();
      const double wall = std::chrono::duration<double>(Clock::now() - t_start).count();
      spdlog::info(
          "stream {:.1f} s, wall {:.1f} s, {:.2f}x real time; frames tracked {}, segmented {}, "
          "skipped for labels {}; keyframes {}; queues: frames {}/{}, segment {}/{}, map {}/{}",
          streamed.load(), wall, wall > 0 ? streamed / wall : 0.0, tracked.load(), segmented.load(),
          skipped_frames.load(), keyframes_tracked.load(), frames.size(), frames.capacity(),
          to_segment.size(), to_segment.capacity(), events.size(), events.capacity());
    }
  }
  source_thread.join();
  tracking_thread.join();
  align_thread.join();
  segment_thread.join();
  events.close();
  map_thread.join();
  failure.rethrow();

  s.frames = tracked;
  s.segmented = segmented;
  s.skipped = skipped_frames;
  s.stream_seconds = last_time - first_time;
  s.wall_seconds = std::chrono::duration<double>(last_tracked_at - first_arrival).count();
  s.peak_frame_queue = frames.peak();
  s.peak_segment_queue = to_segment.peak();
  s.peak_map_queue = events.peak();
  if (s.frames == 0 && !s.cut)
    throw std::runtime_error(o.source.folder + ": the stream ended before its first frame");
  mapper.finish();
  if (s.keyframes == 0 && !s.cut)
    throw std::runtime_error(o.source.folder + ": no keyframe among its " +
                             std::to_string(s.frames) + " frames (the first is frame " +
                             std::to_string(o.keyframe_every / 2) + " with --keyframe-every " +
                             std::to_string(o.keyframe_every) +
                             "): nothing mapped; use a smaller --keyframe-every");
  if (s.frames > 1 && s.odometry_failures == s.frames - 1)
    spdlog::warn(
        "{}: not one of its {} frame pairs could be tracked (no depth? the depth scale or the "
        "camera wrong?): every pose is the first frame's",
        o.source.folder, s.frames - 1);
  mapper.write_final_outputs();
  if (s.keyframes > 0 && s.vertices == 0 && !s.cut)
    throw std::runtime_error(o.source.folder +
                             ": the map is empty: no depth within [depth_min, depth_max] was "
                             "integrated (the depth images, the depth scale or map.depth_max?)");
  if (s.cut && s.keyframes == 0)
    spdlog::warn(
        "the stream was cut before its first keyframe: no map, the trajectory so far only");
  mapper.write_fused_summary(predictor);
  data::write_tum_trajectory((fs::path(o.out) / "trajectory.txt").string(), trajectory);

  auto json = io::Json::object()
                  .set("tool", "mvcnet-live")
                  .set("provenance", io::provenance_json())
                  .set("folder", o.source.folder)
                  .set("model", o.model)
                  .set("mode", o.source.follow ? "follow" : "playback")
                  .set("rate", o.source.rate)
                  .set("deterministic", o.deterministic)
                  .set("cut", s.cut)
                  .set("view_poses", to_string(o.view_poses))
                  .set("keyframe_every", int64_t(o.keyframe_every))
                  .set("radius", int64_t(o.tracker.radius))
                  .set("model_resolution", std::vector<int64_t>{info.width, info.height})
                  .set("camera_resolution", std::vector<int64_t>{d.camera.width, d.camera.height})
                  .set("frames_tracked", int64_t(s.frames))
                  .set("odometry_failures", int64_t(s.odometry_failures))
                  .set("frames_segmented", int64_t(s.segmented))
                  .set("frames_skipped_for_labels", int64_t(s.skipped))
                  .set("keyframes", int64_t(s.keyframes))
                  .set("keyframes_labelled", int64_t(s.keyframes_labelled))
                  .set("keyframes_unlabelled", int64_t(s.keyframes_unlabelled))
                  .set("views_fused", int64_t(s.views_fused))
                  .set("views_skipped", int64_t(s.views_skipped))
                  .set("late_pairs_left_out", int64_t(source.late_pairs()))
                  .set("snapshots", int64_t(s.snapshots))
                  .set("stream_seconds", s.stream_seconds)
                  .set("wall_seconds", s.wall_seconds)
                  .set("real_time_factor", s.real_time_factor())
                  .set("queue_peaks", io::Json::object()
                                          .set("frames", int64_t(s.peak_frame_queue))
                                          .set("segment", int64_t(s.peak_segment_queue))
                                          .set("map", int64_t(s.peak_map_queue)))
                  .set("held_by_fusion_peak", io::Json::object()
                                                  .set("frames", int64_t(s.peak_held_frames))
                                                  .set("scores", int64_t(s.peak_held_scores)))
                  .set("queue_capacities", io::Json::object()
                                               .set("frames", int64_t(o.frame_queue))
                                               .set("segment", int64_t(o.segment_queue))
                                               .set("map", int64_t(o.map_queue)))
                  .set("latency_ms",
                       io::Json::object()
                           .set("arrival_to_tracked", stage_json(s.arrival_to_tracked))
                           .set("track", stage_json(s.track))
                           .set("segment", stage_json(s.segment))
                           .set("align", stage_json(s.align))
                           .set("fuse", stage_json(s.fuse))
                           .set("integrate_depth", stage_json(s.integrate_depth))
                           .set("integrate_labels", stage_json(s.integrate_labels))
                           .set("arrival_to_depth_in_map", stage_json(s.depth_in_map))
                           .set("arrival_to_labels_in_map", stage_json(s.labels_in_map)))
                  .set("map", io::Json::object()
                                  .set("bytes", s.map_bytes)
                                  .set("vertices", s.vertices)
                                  .set("file", "volume.mvcmap"));
  if (!o.config_yaml.empty()) json.set("config", o.config_yaml);
  io::write_text_atomically((fs::path(o.out) / "summary.json").string(), json.dump(2) + "\n");
  return summary;
}

}  // namespace mvcnet::live
