// mvcnet-live against the offline tools and its own promises: the queues and latency
// statistics against hand-computed answers; the keyframe fusion against the chunked
// sums mvcnet-fuse makes; deterministic mode against mvcnet-track (graph off) +
// mvcnet-fuse + mvcnet-map on the same synthetic stream, file for file and byte for byte;
// a slow segmenter that skips labels but tracks every frame within bounded queues; a
// folder followed while it is written; SIGINT leaving a whole map; the TUM sample.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "../common/documented_defaults.h"
#include "../common/shared_data.h"
#include "../common/synthetic_world.h"
#include "../model/model_fixtures.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/fusion/fuse_sequences.h"
#include "mvcnet/io/npy_floats.h"
#include "mvcnet/io/ply.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/live/bounded_queue.h"
#include "mvcnet/live/keyframe_fusion.h"
#include "mvcnet/live/latency_stats.h"
#include "mvcnet/live/live_pipeline.h"
#include "mvcnet/map/build_map.h"
#include "mvcnet/model/bayesian_fusion.h"
#include "mvcnet/model/torchscript_export.h"
#include "mvcnet/pose/track_dataset.h"

namespace mvcnet {
namespace {
namespace fs = std::filesystem;

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Equal bytes, or where the files first differ (never the bytes themselves).
::testing::AssertionResult same_bytes(const fs::path& a, const fs::path& b) {
  const std::string x = bytes_of(a), y = bytes_of(b);
  if (x == y && !x.empty()) return ::testing::AssertionSuccess();
  size_t i = 0;
  while (i < x.size() && i < y.size() && x[i] == y[i]) ++i;
  return ::testing::AssertionFailure() << a << " (" << x.size() << " bytes) and " << b << " ("
                                       << y.size() << " bytes) differ from byte " << i;
}

fs::path fresh_dir(const std::string& name) {
  const auto dir =
      fs::temp_directory_path() / ("mvcnet_live_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(BoundedQueueTest, HoldsAtMostItsCapacityAndDrainsAfterClose) {
  live::BoundedQueue<int> q(2);
  int a = 1, b = 2, c = 3;
  EXPECT_TRUE(q.try_push(a));
  EXPECT_TRUE(q.try_push(b));
  EXPECT_FALSE(q.try_push(c));  // full
  EXPECT_EQ(c, 3);              // left as it was
  // The newest odd item makes room.
  const auto taken = q.take_newest_if([](int v) { return v % 2 == 1; });
  ASSERT_TRUE(taken);
  EXPECT_EQ(*taken, 1);
  EXPECT_TRUE(q.try_push(c));
  EXPECT_EQ(q.peak(), 2u);
  // A producer waiting on a full queue goes on once an item is taken.
  std::thread producer([&] { EXPECT_TRUE(q.push(4)); });
  EXPECT_EQ(*q.pop(), 2);
  producer.join();
  q.close();
  EXPECT_FALSE(q.push(5));
  EXPECT_EQ(*q.pop(), 3);
  EXPECT_EQ(*q.pop(), 4);
  EXPECT_FALSE(q.pop());
  EXPECT_THROW(live::BoundedQueue<int>(0), std::invalid_argument);
}

TEST(LatencyStatsTest, PercentilesWithinOnePercentOfTheSortedSamples) {
  live::LatencyStats s;
  EXPECT_EQ(s.percentile(0.5), 0);
  std::mt19937 rng(3);
  std::lognormal_distribution<double> d(2.0, 1.0);
  std::vector<double> v;
  for (int i = 0; i < 5000; ++i) v.push_back(d(rng)), s.add(v.back());
  std::sort(v.begin(), v.end());
  for (const double q : {0.5, 0.95, 0.99}) {
    const double exact = v[size_t(std::ceil(q * v.size())) - 1];
    EXPECT_GE(s.percentile(q), exact) << q;
    EXPECT_LE(s.percentile(q), exact * 1.0101) << q;
  }
  EXPECT_EQ(s.max(), v.back());
  EXPECT_EQ(s.count(), 5000);
}

// The accumulator, given views one at a time with some skipped, against the chunked
// sum written out by hand (mvcnet-fuse's order) and against bayesian_fuse.
TEST(KeyframeFusionTest, ChunkedSumsAsMvcnetFuseMakesThem) {
  const int64_t K = 5, H = 12, W = 16, N = 7;
  auto gen = at::detail::createCPUGenerator(4);
  const auto scores = torch::randn({N + 1, K, H, W}, gen);
  const auto depth = test::smooth_depth(N + 1, H, W);
  const auto Kmat = test::pinhole(H, W);
  std::vector<Eigen::Matrix4d> T_key_frame(N + 1, Eigen::Matrix4d::Identity());
  for (int64_t j = 1; j <= N; ++j) T_key_frame[size_t(j)](0, 3) = 0.004 * double(j);
  live::KeyframeFusion fusion(10, 0, depth.slice(0, 0, 1), Kmat, 0.05, 3);
  std::map<int, live::ViewScores> ready;
  std::set<int> skipped{12};  // the second view is skipped
  const live::ScoresLookup lookup =
      [&](int index) -> std::pair<live::ViewStatus, const live::ViewScores*> {
    if (skipped.count(index)) return {live::ViewStatus::kSkipped, nullptr};
    const auto it = ready.find(index);
    if (it == ready.end()) return {live::ViewStatus::kUnknown, nullptr};
    return {live::ViewStatus::kReady, &it->second};
  };
  EXPECT_FALSE(fusion.advance(lookup));  // not even the keyframe's scores yet
  for (int64_t j = 1; j <= N; ++j) {
    io::SequenceFrame v;
    v.offset = int(j);
    v.T_key_frame = T_key_frame[size_t(j)];
    fusion.add_view(v);
    if (10 + j != 12) ready[int(10 + j)] = {scores.slice(0, j, j + 1), depth.slice(0, j, j + 1)};
    EXPECT_FALSE(fusion.advance(lookup));
  }
  fusion.views_final();
  // Every view is in, the keyframe's own scores are not: the chunks wait, warped.
  EXPECT_FALSE(fusion.advance(lookup));
  EXPECT_EQ(fusion.fused_views().size(), 6u);
  EXPECT_TRUE(fusion.key_pending());
  EXPECT_EQ(fusion.lowest_needed(), INT32_MAX);  // no view is still wanted
  ready[10] = {scores.slice(0, 0, 1), depth.slice(0, 0, 1)};
  ASSERT_TRUE(fusion.advance(lookup));
  // Hand-made: views 1, 3, 4 | 5, 6, 7 (view 2 skipped), each chunk one warped sum.
  auto chunk = [&](std::vector<int64_t> js) {
    std::vector<at::Tensor> s, d, T;
    for (auto j : js) {
      s.push_back(scores[j].unsqueeze(0));
      d.push_back(depth[j].unsqueeze(0));
      T.push_back(live::frame_key_pose(T_key_frame[size_t(j)]));
    }
    return model::warped_score_sum(at::cat(s), depth.slice(0, 0, 1), at::cat(d), at::stack(T), Kmat,
                                   0.05);
  };
  at::Tensor expected = scores.slice(0, 0, 1).clone();
  expected += chunk({1, 3, 4});
  expected += chunk({5, 6, 7});
  EXPECT_TRUE(torch::equal(fusion.fused_scores(), expected));
  EXPECT_EQ(fusion.fused_views().size(), 6u);
  EXPECT_EQ(fusion.skipped_views(), 1);
  // The Bayesian rule over the same six views in one call: the same up to float sums.
  std::vector<int64_t> used{0, 1, 3, 4, 5, 6, 7};
  auto idx = torch::tensor(used);
  std::vector<at::Tensor> T;
  for (auto j : used) T.push_back(live::frame_key_pose(T_key_frame[size_t(j)]));
  const auto one_call = model::bayesian_fuse(scores.index_select(0, idx),
                                             depth.index_select(0, idx), at::stack(T), Kmat, 0.05);
  EXPECT_TRUE(torch::allclose(fusion.fused_scores(), one_call, 1e-5, 1e-5));
  // Views must come in offset order.
  live::KeyframeFusion f2(0, 0, depth.slice(0, 0, 1), Kmat, 0.05, 2);
  io::SequenceFrame v;
  v.offset = 2;
  f2.add_view(v);
  v.offset = 1;
  EXPECT_THROW(f2.add_view(v), std::logic_error);
}

TEST(LiveConfigTest, ConfigsLiveYamlDocumentsEveryDefaultAndBadValuesNameTheKey) {
  const std::string file = std::string(MVCNET_SOURCE_DIR) + "/configs/live.yaml";
  auto c = config::Config::load(file);
  live::LiveOptions o;
  live::read_live_section(c.root().section("live"), o);
  EXPECT_NO_THROW(c.check_all_read());
  test::expect_documents_defaults(YAML::LoadFile(file), c, file);
  auto bad = config::Config::load(file);
  bad.set("live.view_poses=guessed");
  try {
    live::read_live_config(bad.root(), o);
    ADD_FAILURE();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("live.view_poses"), std::string::npos) << e.what();
  }
  // The live map takes the keyframes' depth: map.geometry all_frames is refused, named.
  auto geometry = config::Config::empty("--set");
  geometry.set("map.geometry=all_frames");
  try {
    live::read_live_config(geometry.root(), o);
    ADD_FAILURE();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("map.geometry"), std::string::npos) << e.what();
  }
}

// A tiny exported model (random weights, 13 classes) at the model resolution.
fs::path tiny_model(const fs::path& dir, int64_t width, int64_t height) {
  const fs::path path = dir / "model.pt";
  if (fs::exists(path)) return path;
  torch::manual_seed(7);
  model::ModelInfo info;
  info.options = test::tiny_options(13);
  for (int c = 0; c < 13; ++c) info.class_names.push_back("c" + std::to_string(c));
  info.width = width;
  info.height = height;
  model::FuseNet net(info.options);
  net->eval();
  model::save_torchscript(net, info, path.string());
  return path;
}

// mvcnet-track's job with the pose graph off (the online map's poses), every 30 frames.
void track_chained(const fs::path& dataset, const fs::path& out) {
  pose::TrackDatasetOptions t;
  t.dataset = dataset.string();
  t.out = out.string();
  t.tracker.graph.enabled = false;
  t.progress = false;
  pose::track_dataset(t);
}

live::LiveOptions live_options(const fs::path& stream, const fs::path& model, const fs::path& out) {
  live::LiveOptions o;
  o.source.folder = stream.string();
  o.model = model.string();
  o.out = out.string();
  o.progress = false;
  o.progress_seconds = 0;
  o.snapshot_seconds = 0;
  o.tracker.graph.enabled = false;
  return o;
}

std::unique_ptr<live::LiveSummary> run(const live::LiveOptions& o) {
  auto predictor = model::Predictor::load(o.model);
  fs::create_directories(o.out);
  std::atomic<bool> stop{false};
  return live::run_live(o, *predictor, stop);
}

class LiveSynthetic : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One room, 75 frames at 30 Hz: keyframes 15, 45 (and 75 is past the end).
    world_ = &test::synthetic_world("live", test::world_options(1, 75, 80, 60, 21));
    dir_ = fresh_dir("synthetic");
    model_ = tiny_model(dir_, 40, 30);
  }
  static fs::path scene() { return *world_ / "scene_000"; }
  // The tool itself on the scene at half speed with snapshots every 0.2 s, its output in
  // `log`; returns once the first snapshot exists (or after 30 s), -1 if it did not start.
  static pid_t start_tool_until_first_snapshot(const fs::path& out, const fs::path& log) {
    fs::create_directories(out.parent_path());
    const pid_t pid = ::fork();
    if (pid == 0) {
      const std::string cmd = std::string(MVCNET_LIVE_TOOL) + " --tum " + scene().string() +
                              " --model " + model_.string() + " --out " + out.string() +
                              " --rate 0.5 --snapshot-every 0.2 --no-progress --threads 1 > " +
                              log.string() + " 2>&1";
      ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    for (int i = 0; pid > 0 && i < 600 && !fs::exists(out / "map.ply"); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return pid;
  }
  static const fs::path* world_;
  static fs::path dir_, model_;
};
const fs::path* LiveSynthetic::world_ = nullptr;
fs::path LiveSynthetic::dir_, LiveSynthetic::model_;

// --deterministic with aligned views: the offline tools' files, byte for byte, when the
// network runs one frame at a time on both sides (mvcnet-fuse --batch 1, live.fuse_batch
// 1): LibTorch's CPU convolutions give a frame other bits in a batch of 8 (1e-7 apart).
TEST_F(LiveSynthetic, DeterministicModeEqualsTheOfflineToolsByteForByte) {
  const fs::path offline = dir_ / "offline" / "scene_000", online = dir_ / "online" / "scene_000";
  track_chained(scene(), offline);
  auto predictor = model::Predictor::load(model_.string());
  fusion::FuseOptions f;
  f.sequences = {offline.string()};
  f.out = (dir_ / "offline_fused").string();
  f.probabilities = true;
  f.progress = false;
  f.batch = 1;
  fusion::fuse_sequences(*predictor, f);
  map::BuildMapOptions m;
  m.fused = f.out;
  m.sequences = {offline.string()};
  m.out = (dir_ / "offline_map").string();
  m.save_volume = true;
  m.progress = false;
  map::build_map(m);

  auto o = live_options(scene(), model_, online);
  o.deterministic = true;
  o.view_poses = live::ViewPoses::kAligned;
  o.fuse_batch = 1;
  const auto s = run(o);
  EXPECT_EQ(s->frames, 75);
  EXPECT_EQ(s->keyframes, 2);
  EXPECT_EQ(s->keyframes_labelled, 2);
  EXPECT_EQ(s->skipped, 0);
  EXPECT_TRUE(same_bytes(online / "trajectory.txt", offline / "trajectory.txt"));
  int sequences = 0;
  for (const auto& e : fs::directory_iterator(offline / "sequences")) {
    EXPECT_TRUE(same_bytes(online / "sequences" / e.path().filename(), e.path()));
    ++sequences;
  }
  EXPECT_EQ(sequences, 2);
  int probabilities = 0;
  for (const auto& e : fs::directory_iterator(fs::path(f.out) / "probabilities")) {
    if (!e.is_regular_file()) continue;
    EXPECT_TRUE(same_bytes(online / "fused" / "probabilities" / e.path().filename(), e.path()));
    ++probabilities;
  }
  EXPECT_EQ(probabilities, 2);
  for (const char* file : {"map.ply", "points.ply", "volume.mvcmap", "map.png"})
    EXPECT_TRUE(same_bytes(online / file, fs::path(m.out) / file));
  // The live map is one mvcnet-map can continue (and score): nothing is left to add.
  map::BuildMapOptions r = m;
  r.fused = (online / "fused").string();
  r.sequences = {online.string()};
  r.resume = (online / "volume.mvcmap").string();
  r.out = (dir_ / "resumed").string();
  r.save_volume = false;
  const auto resumed = map::build_map(r);
  EXPECT_EQ(resumed.resumed_keyframes, 2);
  EXPECT_TRUE(same_bytes(fs::path(r.out) / "map.ply", online / "map.ply"));
}

// The defaults on both sides (chunks of 8 views): the network's batched convolutions
// differ in the last bits, so the fused probabilities agree to 1e-5 and the map's labels
// almost everywhere, not bit for bit (the stated tolerance of docs/live.md).
TEST_F(LiveSynthetic, DeterministicModeWithBatchesOfEightAgreesWithinItsTolerance) {
  const fs::path offline = dir_ / "offline8" / "scene_000", online = dir_ / "online8" / "scene_000";
  track_chained(scene(), offline);
  auto predictor = model::Predictor::load(model_.string());
  fusion::FuseOptions f;
  f.sequences = {offline.string()};
  f.out = (dir_ / "offline8_fused").string();
  f.probabilities = true;
  f.progress = false;
  fusion::fuse_sequences(*predictor, f);
  map::BuildMapOptions m;
  m.fused = f.out;
  m.sequences = {offline.string()};
  m.out = (dir_ / "offline8_map").string();
  m.progress = false;
  map::build_map(m);
  auto o = live_options(scene(), model_, online);
  o.deterministic = true;
  o.view_poses = live::ViewPoses::kAligned;
  run(o);
  EXPECT_TRUE(same_bytes(online / "trajectory.txt", offline / "trajectory.txt"));
  double worst = 0;
  for (const auto& e : fs::directory_iterator(fs::path(f.out) / "probabilities")) {
    if (!e.is_regular_file()) continue;
    const auto a = io::read_npy_floats(e.path().string());
    const auto b =
        io::read_npy_floats((online / "fused" / "probabilities" / e.path().filename()).string());
    ASSERT_EQ(a.shape, b.shape);
    for (size_t i = 0; i < a.values.size(); ++i)
      worst = std::max(worst, double(std::abs(a.values[i] - b.values[i])));
  }
  EXPECT_LE(worst, 1e-5);
  const auto x = io::read_ply((online / "map.ply").string());
  const auto y = io::read_ply((fs::path(m.out) / "map.ply").string());
  ASSERT_NEAR(double(x.positions.size()), double(y.positions.size()), 0.001 * y.positions.size());
  EXPECT_EQ(x.positions.size(), y.positions.size());  // the same TSDF: geometry is exact
  int64_t same = 0;
  for (size_t i = 0; i < std::min(x.labels.size(), y.labels.size()); ++i)
    same += x.labels[i] == y.labels[i];
  EXPECT_GE(double(same), 0.999 * double(y.labels.size()));
}

// Chained view poses (the default): each view's pose is the chain's, the frames'
// trajectory is mvcnet-track's, and every frame's depth and labels reach the map.
TEST_F(LiveSynthetic, ChainedViewsTakeTheChainsPoses) {
  const fs::path out = dir_ / "chained" / "scene_000";
  auto o = live_options(scene(), model_, out);
  o.deterministic = true;
  const auto s = run(o);
  EXPECT_EQ(s->frames, 75);
  EXPECT_EQ(s->keyframes_labelled, 2);
  // The views' poses against mvcnet-track's chained trajectory (its own run).
  track_chained(scene(), (dir_ / "chained_track"));
  const auto trajectory =
      data::read_tum_trajectory((dir_ / "chained_track" / "trajectory.txt").string());
  ASSERT_EQ(trajectory.size(), 75u);
  std::map<double, Eigen::Matrix4d> pose_at;
  for (const auto& [t, T] : trajectory) pose_at[t] = T.matrix();
  for (const auto& e : fs::directory_iterator(out / "sequences")) {
    const auto seq = io::read_sequence(e.path().string());
    // Keyframe 45 has 15 views on either side; keyframe 15 has 15 before (0..14) too.
    EXPECT_EQ(seq.frames.size(), 30u) << e.path();
    for (const auto& f : seq.frames) {
      // The trajectory file holds 9 digits: within 1e-6 of the chain's products.
      const Eigen::Matrix4d expected =
          pose_at.lower_bound(seq.keyframe_timestamp - 1e-7)->second.inverse() *
          pose_at.lower_bound(f.timestamp - 1e-7)->second;
      EXPECT_LT((f.T_key_frame - expected).cwiseAbs().maxCoeff(), 1e-5);
    }
  }
  const auto mesh = io::read_ply((out / "map.ply").string());
  int64_t labelled = 0;
  for (const int l : mesh.labels) labelled += l > 0;
  EXPECT_GT(mesh.positions.size(), 1000u);
  EXPECT_GT(labelled, int64_t(mesh.positions.size()) / 2);
}

// A network far slower than the stream: labels are skipped, every frame is tracked at
// the stream's rate, the queues stay within their capacities, keyframes get labels first.
TEST_F(LiveSynthetic, ASlowSegmenterSkipsLabelsAndTracksEveryFrame) {
  const fs::path out = dir_ / "slow" / "scene_000";
  auto o = live_options(scene(), model_, out);
  o.source.rate = 1;  // 30 Hz
  o.segment_delay_ms = 400;
  const auto s = run(o);
  EXPECT_EQ(s->frames, 75);
  EXPECT_EQ(s->odometry_failures, 0);
  EXPECT_GT(s->skipped, 50);  // 2.5 s of stream, the network takes 0.4 s a frame
  EXPECT_LE(s->segmented, 12);
  EXPECT_EQ(s->keyframes_labelled, 2);  // keyframes displace other frames
  // What fusion holds, however late the network is: the frames before the next keyframe
  // (the radius), and the scores of one unfinished chunk per open keyframe plus the
  // next keyframe's earlier views (75 frames here: a leak would hold them all).
  EXPECT_LE(s->peak_held_frames, size_t(o.tracker.radius + 2));
  EXPECT_LE(s->peak_held_scores, size_t(o.tracker.radius + 2 * o.fuse_batch));
  // Tracking kept up with the stream: within 20 % of real time.
  EXPECT_GT(s->real_time_factor(), 0.8);
  EXPECT_TRUE(fs::exists(out / "map.ply"));
}

// --follow: frames appear while the stream runs (each image before its line, lines
// written in two pieces), the end marker ends it; the result is the playback's.
TEST_F(LiveSynthetic, AFollowedFolderGivesThePlaybacksTrajectory) {
  const fs::path rec = dir_ / "recording";
  fs::create_directories(rec / "rgb");
  fs::create_directories(rec / "depth");
  fs::copy_file(scene() / "camera.yaml", rec / "camera.yaml");
  std::ofstream(rec / "rgb.txt") << "# colour images\n";
  std::ofstream(rec / "depth.txt") << "# depth images\n";
  const auto frames = data::read_tum_dataset(scene().string()).frames;
  const int n = 40;
  std::thread recorder([&] {
    for (int i = 0; i < n; ++i) {
      const auto& f = frames[size_t(i)];
      fs::copy_file(scene() / f.rgb, rec / f.rgb);
      fs::copy_file(scene() / f.depth, rec / f.depth);
      std::ofstream rgb(rec / "rgb.txt", std::ios::app), depth(rec / "depth.txt", std::ios::app);
      const std::string r = data::format_timestamp(f.rgb_time) + " " + f.rgb;
      rgb << r.substr(0, 5) << std::flush;  // half a line first
      // The last lines without their newline (a recorder that stops mid-file).
      const std::string end = i + 1 < n ? "\n" : "";
      depth << data::format_timestamp(f.depth_time) << " " << f.depth << end << std::flush;
      std::this_thread::sleep_for(std::chrono::milliseconds(15));
      rgb << r.substr(5) << end << std::flush;
    }
    std::ofstream(rec / live::FrameSource::kEndMarker) << "";
  });
  auto o = live_options(rec, model_, dir_ / "followed" / "scene_000");
  o.source.follow = true;
  o.deterministic = true;
  const auto s = run(o);
  recorder.join();
  EXPECT_EQ(s->frames, n);
  // The first n frames of mvcnet-track's chained trajectory of the whole folder (the
  // chain is causal: later frames do not change earlier poses).
  track_chained(scene(), (dir_ / "followed_track"));
  const auto played =
      data::read_tum_trajectory((dir_ / "followed_track" / "trajectory.txt").string());
  const auto followed =
      data::read_tum_trajectory((dir_ / "followed" / "scene_000" / "trajectory.txt").string());
  ASSERT_EQ(followed.size(), size_t(n));
  ASSERT_GE(played.size(), size_t(n));
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(followed[size_t(i)].first, played[size_t(i)].first);
    EXPECT_TRUE(followed[size_t(i)].second.isApprox(played[size_t(i)].second, 1e-12)) << i;
  }
}

// --follow without the end marker: the idle timeout ends the recording with every frame.
TEST_F(LiveSynthetic, AFollowedFolderEndsAfterTheIdleTimeout) {
  const fs::path rec = dir_ / "idle";
  fs::create_directories(rec / "rgb");
  fs::create_directories(rec / "depth");
  fs::copy_file(scene() / "camera.yaml", rec / "camera.yaml");
  const auto frames = data::read_tum_dataset(scene().string()).frames;
  std::ofstream rgb(rec / "rgb.txt"), depth(rec / "depth.txt");
  for (int i = 0; i < 20; ++i) {
    const auto& f = frames[size_t(i)];
    fs::copy_file(scene() / f.rgb, rec / f.rgb);
    fs::copy_file(scene() / f.depth, rec / f.depth);
    rgb << data::format_timestamp(f.rgb_time) << " " << f.rgb << "\n";
    depth << data::format_timestamp(f.depth_time) << " " << f.depth << "\n";
  }
  rgb.close();
  depth.close();
  auto o = live_options(rec, model_, dir_ / "idle_out" / "scene_000");
  o.source.follow = true;
  o.source.idle_timeout = 0.5;
  const auto t0 = std::chrono::steady_clock::now();
  const auto s = run(o);
  EXPECT_EQ(s->frames, 20);
  EXPECT_EQ(s->keyframes, 1);
  EXPECT_FALSE(s->cut);
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
}

// Reruns into an earlier output: a model that does not fit leaves it as it was; a
// folder another tool wrote inside it (mvcnet-eval's default under fused/) is refused;
// a stream with no keyframe is an error before anything is written.
TEST_F(LiveSynthetic, ARerunNeverTakesOtherFilesAndBadInputLeavesTheOutputAsItWas) {
  const fs::path out = dir_ / "rerun" / "scene_000";
  run(live_options(scene(), model_, out));
  ASSERT_TRUE(fs::exists(out / "map.ply"));
  const std::string map_before = bytes_of(out / "map.ply");
  auto error_of = [&](live::LiveOptions o) {
    try {
      run(o);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // A model of another aspect ratio: refused naming it, the earlier map still there.
  fs::create_directories(dir_ / "square");
  const auto square = tiny_model(dir_ / "square", 32, 32);
  auto o = live_options(scene(), square, out);
  std::string e = error_of(o);
  EXPECT_NE(e.find(square.string()), std::string::npos) << e;
  EXPECT_EQ(bytes_of(out / "map.ply"), map_before);
  // No keyframe in the stream: refused before anything is replaced.
  o = live_options(scene(), model_, out);
  o.keyframe_every = 1000;
  e = error_of(o);
  EXPECT_NE(e.find("--keyframe-every"), std::string::npos) << e;
  EXPECT_EQ(bytes_of(out / "map.ply"), map_before);
  // Another tool's output inside it, two levels down: refused, naming it, kept.
  fs::create_directories(out / "fused" / "eval");
  std::ofstream(out / "fused" / "eval" / ".mvcnet-output") << "mvcnet-eval\n";
  std::ofstream(out / "fused" / "eval" / "report.json") << "{}\n";
  e = error_of(live_options(scene(), model_, out));
  EXPECT_NE(e.find("mvcnet-eval"), std::string::npos) << e;
  EXPECT_TRUE(fs::exists(out / "fused" / "eval" / "report.json"));
  EXPECT_EQ(bytes_of(out / "map.ply"), map_before);
}

// SIGINT while the stream plays: exit 0, the stream marked cut, a whole map written.
TEST_F(LiveSynthetic, SigintWritesAWholeMapAndExitsZero) {
  const fs::path out = dir_ / "signal" / "scene_000", log = dir_ / "signal.log";
  // 75 frames at half speed take 5 s; the signal comes once the first keyframe (frame 15)
  // is in a snapshot, however long the start took.
  const pid_t pid = start_tool_until_first_snapshot(out, log);
  ASSERT_GT(pid, 0);
  ::kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << bytes_of(log);
  EXPECT_EQ(WEXITSTATUS(status), 0) << bytes_of(log);
  const std::string summary = bytes_of(out / "summary.json");
  EXPECT_NE(summary.find("\"cut\": true"), std::string::npos) << summary;
  EXPECT_NE(bytes_of(log).find("the stream was cut"), std::string::npos) << bytes_of(log);
  const auto mesh = io::read_ply((out / "map.ply").string());
  EXPECT_GT(mesh.triangles.size(), 100u);
  const auto trajectory = data::read_tum_trajectory((out / "trajectory.txt").string());
  EXPECT_GT(trajectory.size(), 15u);
  EXPECT_LT(trajectory.size(), 75u);
}

// kill -9 while snapshots are being written: the last snapshot is a whole mesh.
TEST_F(LiveSynthetic, KillNineLeavesTheLastSnapshotWhole) {
  const fs::path out = dir_ / "killed" / "scene_000", log = dir_ / "killed.log";
  // Once the first snapshot is written, in the middle of the next ones (every 0.2 s).
  const pid_t pid = start_tool_until_first_snapshot(out, log);
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  ::kill(pid, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << bytes_of(log);
  ASSERT_TRUE(fs::exists(out / "map.ply")) << bytes_of(log);
  const auto mesh = io::read_ply((out / "map.ply").string());  // throws on a torn file
  EXPECT_GT(mesh.triangles.size(), 100u);
  EXPECT_FALSE(fs::exists(out / "summary.json"));  // the run did not finish
}

// The TUM sample (640x480, 60 frames of fr1_rpy): every frame tracked, the trajectory
// mvcnet-track's (graph off).
TEST(LiveTum, TracksEveryFrameOfTheTumSampleAsMvcnetTrackDoes) {
  const auto shared = test::shared_data();
  if (shared.empty()) GTEST_SKIP() << "../shared/data is not beside this checkout (a user's clone)";
  const fs::path tum = shared / "tum_fr1_rpy_400", dir = fresh_dir("tum");
  const auto model = tiny_model(dir, 80, 60);
  track_chained(tum, (dir / "track"));
  auto o = live_options(tum, model, dir / "live");
  const auto s = run(o);
  EXPECT_EQ(s->frames, int(data::read_tum_dataset(tum.string()).frames.size()));
  EXPECT_EQ(s->keyframes, 2);
  EXPECT_TRUE(same_bytes(dir / "live" / "trajectory.txt", dir / "track" / "trajectory.txt"));
  EXPECT_TRUE(fs::exists(dir / "live" / "map.ply"));
}

}  // namespace
}  // namespace mvcnet
