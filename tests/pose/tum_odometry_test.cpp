// Frame-to-frame odometry on the real TUM sequences in ../shared/data, against their
// ground truth: relative pose error per frame (RMSE), a regression guard with bounds
// slightly above the measured values (fr1_desk_9: 2.6 mm, 0.27 deg; fr1_rpy_400:
// 7.1 mm, 0.58 deg at 640x480), and the colour-depth delay compensation's effect.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/pose/dense_odometry.h"
#include "mvcnet/pose/track_dataset.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

fs::path shared_data() {
  const fs::path p = fs::path(MVCNET_SOURCE_DIR) / ".." / "shared" / "data";
  return fs::is_directory(p) ? fs::canonical(p) : fs::path();
}

struct Rpe {
  double t_rmse_m, r_rmse_deg;
  int pairs, failures;
};

Rpe frame_to_frame(const std::string& dir, bool compensate = true) {
  const auto d = data::read_tum_dataset(dir);
  pose::OdometryOptions options;
  options.compensate_depth_delay = compensate;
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

TEST(TumOdometry, RelativePoseErrorOnRealSequences) {
  const fs::path data = shared_data();
  if (data.empty())
    GTEST_SKIP() << "../shared/data is not beside this clone: real-data test skipped";
  for (auto [name, t_bound, r_bound] :
       {std::tuple<const char*, double, double>{"tum_fr1_desk_9", 0.0027, 0.29},
        {"tum_fr1_rpy_400", 0.0072, 0.60}}) {
    const auto e = frame_to_frame((data / name).string());
    std::printf("%s: RPE per frame %.2f mm, %.3f deg over %d pairs, %d failed\n", name,
                1e3 * e.t_rmse_m, e.r_rmse_deg, e.pairs, e.failures);
    EXPECT_EQ(e.failures, 0) << name;
    EXPECT_LT(e.t_rmse_m, t_bound) << name;
    EXPECT_LT(e.r_rmse_deg, r_bound) << name;
  }
  // fr1_rpy turns at up to 150 deg/s, with depth 12-20 ms off the colour: unmoved, the
  // depth pulls the rotation off (measured 0.95 deg against 0.58).
  const auto plain = frame_to_frame((data / "tum_fr1_rpy_400").string(), false);
  std::printf("tum_fr1_rpy_400 without delay compensation: %.2f mm, %.3f deg\n",
              1e3 * plain.t_rmse_m, plain.r_rmse_deg);
  EXPECT_GT(plain.r_rmse_deg, 0.8);
}

// The keyframe pose graph on the real sequences (a keyframe every 10 frames; fr1_desk_9
// every 3). Neither revisits a place, so by default there is no loop edge and the graph
// keeps the chain; with loops allowed between nearby keyframes (loop_min_seconds 0) the
// direct alignments join in and the result must stay within 25% of the chain's ATE
// (measured: +2% and +14%, README, Pose).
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
