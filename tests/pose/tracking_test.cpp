#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "../common/synthetic_world.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/pose/track_dataset.h"
#include "mvcnet/pose/trajectory_metrics.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

geometry::Pose pose_at(double t) {
  geometry::Pose T = geometry::Pose::Identity();
  T.translation() = Eigen::Vector3d(0.3 * t, 0.1 * std::sin(t), 1.5);
  T.linear() = Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

TEST(TrajectoryMetrics, RpeAndAteOnKnownTrajectories) {
  pose::Trajectory truth, same, moved, noisy;
  geometry::Pose offset = geometry::Pose::Identity();
  offset.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  offset.translation() = Eigen::Vector3d(3, -2, 1);
  for (int i = 0; i < 90; ++i) {
    const double t = i / 30.0;
    truth.push_back({t, pose_at(t)});
    same.push_back({t, pose_at(t)});
    moved.push_back({t, offset * pose_at(t)});  // the same motion in another world frame
    geometry::Pose e = geometry::Pose::Identity();
    e.translation() = Eigen::Vector3d(i % 2 ? 0.001 : -0.001, 0, 0);  // +-1 mm in the camera frame
    noisy.push_back({t, pose_at(t) * e});
  }
  EXPECT_NEAR(pose::relative_pose_error(same, truth, 0, 1).translation_rmse, 0, 1e-12);
  EXPECT_NEAR(pose::relative_pose_error(moved, truth, 0, 1).translation_rmse, 0,
              1e-9);  // RPE ignores the frame
  EXPECT_NEAR(pose::absolute_trajectory_error(moved, truth).rmse, 0, 1e-9);  // ATE aligns it
  EXPECT_EQ(pose::absolute_trajectory_error(moved, truth).matched, 90);
  // Alternating 1 mm offsets: consecutive relative poses are off by 2 mm.
  const auto r = pose::relative_pose_error(noisy, truth, 0, 1);
  EXPECT_EQ(r.pairs, 89);
  EXPECT_NEAR(r.translation_rmse, 0.002,
              1e-7);  // (one offset is seen through the small relative rotation)
  EXPECT_NEAR(r.rotation_rmse_deg, 0, 1e-9);
  EXPECT_EQ(pose::relative_pose_error(noisy, truth, 1.0).pairs, 60);  // 1 s apart
}

TEST(Tracking, SyntheticSceneSequenceFilesMatchTheTruePoses) {
  const fs::path base = fs::temp_directory_path() / "mvcnet_tracking_test";
  fs::remove_all(base);
  const auto world = synthetic_world("tracking_test", world_options(1, 40, 160, 120, /*seed=*/21));
  pose::TrackDatasetOptions t;
  t.dataset = (world / "scene_000").string();
  t.out = (base / "track").string();
  t.keyframe_every = 20;
  t.tracker.radius = 8;
  t.evaluate = (world / "scene_000/groundtruth.txt").string();
  t.progress = false;
  const auto s = pose::track_dataset(t);
  EXPECT_EQ(s.frames, 40);
  EXPECT_EQ(s.keyframes, 2);
  EXPECT_EQ(s.failed, 0);
  EXPECT_EQ(s.tracked, 2 * 16);
  std::printf("synthetic 160x120: RPE per frame %.2f mm / %.3f deg, ATE %.1f mm\n",
              1e3 * s.optimised.rpe_frame_t, s.optimised.rpe_frame_r_deg, 1e3 * s.optimised.ate);
  EXPECT_LT(s.optimised.rpe_frame_t, 0.004);
  EXPECT_LT(s.optimised.rpe_frame_r_deg, 0.15);
  EXPECT_LT(s.chained.rpe_frame_t, 0.004);
  // Two keyframes, one edge between them (chained, the default).
  EXPECT_TRUE(s.graph);
  EXPECT_EQ(s.chained_edges, 1);
  EXPECT_EQ(s.aligned_edges + s.loop_edges, 0);
  EXPECT_EQ(s.graph_termination, pose::PoseGraphTermination::kConverged);
  for (const char* f : {"trajectory.txt", "trajectory_chained.txt", "pose_graph.json",
                        "summary.json", "evaluation.json", "trajectory.png"})
    EXPECT_TRUE(fs::exists(base / "track" / f)) << f;
  // Each sequence file's T_key_frame against the true relative pose.
  const auto truth = data::read_tum_dataset(t.dataset);
  std::map<double, geometry::Pose> by_time;
  for (const auto& f : truth.frames) by_time[f.rgb_time] = *f.T_world_cam;
  std::map<double, geometry::Pose> written;
  for (const auto& [time, pose] :
       data::read_tum_trajectory((base / "track/trajectory.txt").string()))
    written[time] = pose;
  double worst_t = 0, worst_r = 0;
  for (const auto& e : fs::directory_iterator(base / "track/sequences")) {
    const auto seq = io::read_sequence(e.path().string());
    io::check_sequence_images(seq);
    EXPECT_FALSE(seq.keyframe_labels.empty());  // synthetic frames are labelled
    for (const auto& f : seq.frames) {
      const geometry::Pose T_true =
          by_time.lower_bound(seq.keyframe_timestamp - 1e-6)->second.inverse() *
          by_time.lower_bound(f.timestamp - 1e-6)->second;
      const geometry::Pose err = T_true.inverse() * geometry::Pose(f.T_key_frame);
      worst_t = std::max(worst_t, err.translation().norm());
      worst_r = std::max(worst_r, Eigen::AngleAxisd(err.rotation()).angle() * 180 / M_PI);
      EXPECT_EQ(f.quality.source, "odometry");
    }
    // The keyframe's world pose (version 2): the trajectory's pose at the keyframe (no
    // loop here, so the graph keeps the chain), and near the truth relative to frame 0
    // (the chain's drift over 30 frames at 160x120 is measured 8 cm, 1.8 deg).
    ASSERT_TRUE(seq.T_world_key.has_value());
    EXPECT_TRUE(geometry::Pose(*seq.T_world_key)
                    .isApprox(written.lower_bound(seq.keyframe_timestamp - 1e-6)->second, 1e-6));
    const geometry::Pose T_true = truth.frames[0].T_world_cam->inverse() *
                                  by_time.lower_bound(seq.keyframe_timestamp - 1e-6)->second;
    const geometry::Pose err = T_true.inverse() * geometry::Pose(*seq.T_world_key);
    EXPECT_LT(err.translation().norm(), 0.15);
    EXPECT_LT(Eigen::AngleAxisd(err.rotation()).angle() * 180 / M_PI, 3.0);
  }
  EXPECT_LT(worst_t, 0.02);
  EXPECT_LT(worst_r, 1.0);
  // A keyframe list naming a timestamp that is not in the data.
  std::ofstream(base / "keys.txt") << "# timestamp\n12.5 0 train\n";
  t.keyframes_file = (base / "keys.txt").string();
  try {
    pose::track_dataset(t);
    ADD_FAILURE() << "accepted a missing keyframe";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("keys.txt:2"), std::string::npos) << e.what();
  }
  fs::remove_all(base);
}

// A sparse-label scene (mvcnet-synth --sparse-labels) tracked through its keyframes.txt,
// as scripts/track_dataset.sh does: the labelled frames become the keyframes, each
// sequence file names its keyframe's labels, and no view is a labelled frame.
TEST(Tracking, ASparseLabelSceneIsTrackedAtItsLabelledKeyframes) {
  const fs::path base = fs::temp_directory_path() / "mvcnet_tracking_sparse_test";
  fs::remove_all(base);
  auto o = world_options(1, 31, 96, 72, /*seed=*/22);
  o.keyframe_every = 10;  // frames 5, 15, 25 labelled
  o.radius = 4;
  o.sparse_labels = true;
  const auto world = synthetic_world("tracking_sparse_test", o);
  pose::TrackDatasetOptions t;
  t.dataset = (world / "scene_000").string();
  t.keyframes_file = (world / "scene_000/keyframes.txt").string();
  t.out = (base / "track").string();
  t.tracker.radius = 4;
  t.progress = false;
  const auto s = pose::track_dataset(t);
  EXPECT_EQ(s.keyframes, 3);
  EXPECT_EQ(s.failed, 0);
  std::set<std::string> labelled;
  for (const auto& e : fs::directory_iterator(world / "scene_000/label"))
    labelled.insert(e.path().filename().string());
  ASSERT_EQ(labelled.size(), 3u);
  int files = 0;
  for (const auto& e : fs::directory_iterator(base / "track/sequences")) {
    const auto seq = io::read_sequence(e.path().string());
    ASSERT_FALSE(seq.keyframe_labels.empty()) << e.path();
    EXPECT_TRUE(labelled.count(fs::path(seq.keyframe_labels).filename().string()));
    EXPECT_EQ(seq.frames.size(), 8u);
    for (const auto& f : seq.frames)
      EXPECT_FALSE(labelled.count(fs::path(f.rgb).filename().string())) << f.rgb;
    ++files;
  }
  EXPECT_EQ(files, 3);
  fs::remove_all(base);
}

}  // namespace
}  // namespace mvcnet::test
