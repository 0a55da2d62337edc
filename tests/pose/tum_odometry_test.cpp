// Frame-to-frame odometry on the real TUM sequences in ../shared/data, against their
// ground truth: relative pose error per frame (RMSE) of the default (joint) objective held
// to the peers' (docs/benchmarks.md, Odometry: below DVO's objective, run here on the same frames, and
// below the best peer of the benchmark where docs/benchmarks.md claims it), and the colour-depth delay
// compensation's effect as a ratio.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "../common/shared_data.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/pose/dense_odometry.h"
#include "mvcnet/pose/track_dataset.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

struct Rpe {
  double t_rmse_m, r_rmse_deg;
  int pairs, failures;
};

Rpe frame_to_frame(const std::string& dir, bool compensate = true,
                   pose::Objective objective = pose::Objective::kJoint) {
  const auto d = data::read_tum_dataset(dir);
  pose::OdometryOptions options;
  options.compensate_depth_delay = compensate;
  options.objective = objective;
  pose::DenseOdometry dvo(options);
  double t2 = 0, r2 = 0;
  int pairs = 0, failures = 0;
  pose::RgbdFrame prev;
  geometry::Pose motion = geometry::Pose::Identity();
  for (size_t i = 0; i < d.frames.size(); ++i) {
    const auto& f = d.frames[i];
    const auto frame = pose::read_tum_frame(d, i);
    if (i > 0) {
      dvo.set_reference(prev);
      const auto r = dvo.track(frame, motion);  // constant-velocity start
      if (!r.success) {
        ++failures;
      } else if (!f.T_world_cam || !d.frames[i - 1].T_world_cam) {
        motion = r.T_cur_ref;  // no ground truth within 0.02 s for this pair
      } else {
        motion = r.T_cur_ref;
        const geometry::Pose truth =
            f.T_world_cam->inverse() * *d.frames[i - 1].T_world_cam;  // T_cur_prev
        const geometry::Pose e = truth.inverse() * r.T_cur_ref;
        t2 += e.translation().squaredNorm();
        const double a = Eigen::AngleAxisd(e.rotation()).angle() * 180 / M_PI;
        r2 += a * a;
        ++pairs;
      }
    }
    prev = frame;
  }
  return {std::sqrt(t2 / std::max(1, pairs)), std::sqrt(r2 / std::max(1, pairs)), pairs, failures};
}

// The peers' RPE per frame at 640x480 (mvcnet_bench_odometry, docs/benchmarks.md's Odometry table,
// 2026-12-17, identical in its three runs; default parameters; scripts/bench.sh odometry
// measures them again): OpenCV's RgbdOdometry, RgbdICPOdometry and FastICPOdometry and
// Open3D's hybrid RGB-D odometry. The bounds below are the best of them.
struct PeerRpe {
  const char* sequence;
  double best_t_m;     // the lowest translation RPE of the peers
  const char* best_t;  // whose
  double best_r_deg;   // the lowest rotation RPE of the peers
  const char* best_r;
};
constexpr PeerRpe kFr1Desk9{"tum_fr1_desk_9", 0.00267, "FastICPOdometry", 0.290, "FastICPOdometry"};
constexpr PeerRpe kFr1Rpy400{"tum_fr1_rpy_400", 0.00436, "FastICPOdometry", 0.566, "RgbdOdometry"};
constexpr double kRgbdOdometryRpy400T = 0.00704;  // the photometric peer's translation

TEST(TumOdometry, RelativePoseErrorOnRealSequencesAgainstThePeers) {
  const fs::path data = shared_data();
  if (data.empty())
    GTEST_SKIP() << "../shared/data is not beside this clone: real-data test skipped";
  Rpe joint[2], dvo[2];
  const PeerRpe* peers[2] = {&kFr1Desk9, &kFr1Rpy400};
  for (int k = 0; k < 2; ++k) {
    const char* name = peers[k]->sequence;
    joint[k] = frame_to_frame((data / name).string());
    dvo[k] = frame_to_frame((data / name).string(), true, pose::Objective::kDvo);
    std::printf(
        "%s: RPE per frame %.2f mm, %.3f deg over %d pairs, %d failed (DVO's objective %.2f mm, "
        "%.3f deg; best peer %.2f mm, %.3f deg)\n",
        name, 1e3 * joint[k].t_rmse_m, joint[k].r_rmse_deg, joint[k].pairs, joint[k].failures,
        1e3 * dvo[k].t_rmse_m, dvo[k].r_rmse_deg, 1e3 * peers[k]->best_t_m, peers[k]->best_r_deg);
    EXPECT_EQ(joint[k].failures, 0) << name;
    EXPECT_EQ(dvo[k].failures, 0) << name;
    EXPECT_GT(joint[k].pairs, k == 0 ? 6 : 50) << name;
    // "Against our DVO objective the joint one has the lower RPE everywhere."
    EXPECT_LT(joint[k].t_rmse_m, dvo[k].t_rmse_m) << name;
    EXPECT_LT(joint[k].r_rmse_deg, dvo[k].r_rmse_deg) << name;
  }
  // fr1_desk_9: below every peer, translation and rotation.
  EXPECT_LT(joint[0].t_rmse_m, kFr1Desk9.best_t_m) << "behind " << kFr1Desk9.best_t;
  EXPECT_LT(joint[0].r_rmse_deg, kFr1Desk9.best_r_deg) << "behind " << kFr1Desk9.best_r;
  // fr1_rpy_400: the best rotation of all; the translation below the photometric peer's
  // (RgbdOdometry) but not the ICP peers' (docs/benchmarks.md: not met).
  EXPECT_LT(joint[1].r_rmse_deg, kFr1Rpy400.best_r_deg) << "behind " << kFr1Rpy400.best_r;
  EXPECT_LT(joint[1].t_rmse_m, kRgbdOdometryRpy400T) << "behind RgbdOdometry";
  EXPECT_GT(joint[1].t_rmse_m, kFr1Rpy400.best_t_m)
      << "now below " << kFr1Rpy400.best_t << ": docs/benchmarks.md's 'not met' is out of date";
  // fr1_rpy turns at up to 150 deg/s, with depth 12-20 ms off the colour: unmoved, the
  // depth pulls the rotation off (docs/benchmarks.md: 0.903 deg against 0.561, a ratio of 0.62).
  const auto plain = frame_to_frame((data / "tum_fr1_rpy_400").string(), false);
  std::printf("tum_fr1_rpy_400 without delay compensation: %.2f mm, %.3f deg (ratio %.2f, %.2f)\n",
              1e3 * plain.t_rmse_m, plain.r_rmse_deg, joint[1].t_rmse_m / plain.t_rmse_m,
              joint[1].r_rmse_deg / plain.r_rmse_deg);
  EXPECT_LT(joint[1].r_rmse_deg, 0.7 * plain.r_rmse_deg);
  EXPECT_LT(joint[1].t_rmse_m, plain.t_rmse_m);
}

// The keyframe pose graph on the real sequences (a keyframe every 10 frames; fr1_desk_9
// every 3). Neither revisits a place, so by default there is no loop edge and the graph
// keeps the chain; with loops allowed between nearby keyframes (loop_min_seconds 0) the
// direct alignments join in and the result must stay within 25% of the chain's ATE
// (measured: +2% and +14%, docs/design.md, Pose).
TEST(TumOdometry, PoseGraphKeepsTheChainWithoutRevisitsAndBoundsNearbyLoops) {
  const fs::path data = shared_data();
  if (data.empty())
    GTEST_SKIP() << "../shared/data is not beside this clone: real-data test skipped";
  for (auto [name, every] :
       {std::pair<const char*, int>{"tum_fr1_desk_9", 3}, {"tum_fr1_rpy_400", 10}}) {
    const fs::path out = fs::temp_directory_path() / ("mvcnet_tum_graph_" + std::string(name));
    fs::remove_all(out);
    pose::TrackDatasetOptions t;
    t.dataset = (data / name).string();
    t.out = out.string();
    t.keyframe_every = every;
    t.tracker.radius = 2;
    t.evaluate = (data / name / "groundtruth.txt").string();
    t.progress = false;
    for (const double loop_min_seconds : {2.0, 0.0}) {
      t.tracker.graph.loop_min_seconds = loop_min_seconds;
      fs::remove_all(out);
      const auto s = pose::track_dataset(t);
      std::printf(
          "%s, loops from %.0f s: ATE chained %.2f mm, graph %.2f mm (keyframes %.2f -> "
          "%.2f mm); %d aligned, %d chained, %d loop edges\n",
          name, loop_min_seconds, 1e3 * s.chained.ate, 1e3 * s.optimised.ate,
          1e3 * s.chained.keyframe_ate, 1e3 * s.optimised.keyframe_ate, s.aligned_edges,
          s.chained_edges, s.loop_edges);
      EXPECT_EQ(s.graph_termination, pose::PoseGraphTermination::kConverged) << name;
      EXPECT_EQ(s.chained_edges, s.keyframes - 1) << name;
      if (loop_min_seconds > 0) {
        EXPECT_EQ(s.loop_edges, 0) << name;
        EXPECT_NEAR(s.optimised.ate, s.chained.ate, 1e-6) << name;
      } else {
        EXPECT_GT(s.loop_edges, 0) << name;
        EXPECT_LT(s.optimised.ate, 1.25 * s.chained.ate) << name;
      }
    }
    fs::remove_all(out);
  }
}

}  // namespace
}  // namespace mvcnet::test
