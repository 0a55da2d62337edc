#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <limits>

#include "mvcnet/data/synth/dataset_writer.h"
#include "mvcnet/data/synth/trajectory.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/pose/dense_odometry.h"
#include "mvcnet/pose/depth_sync.h"
#include "mvcnet_cpu/cpu_features.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;
using namespace mvcnet::data::synth;

struct Errors {
  double t_mm, r_deg;
};
Errors errors(const geometry::Pose& estimate, const geometry::Pose& truth) {
  const geometry::Pose d = truth.inverse() * estimate;
  return {1e3 * d.translation().norm(), Eigen::AngleAxisd(d.rotation()).angle() * 180 / M_PI};
}

// How far an estimate moves the reference's pixels from where the true motion puts them:
// the RMS over the pixels with depth of |pi(T_est X) - pi(T_true X)| in the current image,
// X = Z K^-1 [u v 1]^T. An image-space bound is what the data can support: the descent
// aligns intensities and depths that are sampled at whole pixels, and stops once its
// increment is below `precision` (1e-5).
double reprojection_rms_px(const pose::RgbdFrame& ref, const geometry::Pose& estimate,
                           const geometry::Pose& truth) {
  const auto& c = ref.camera;
  double sum = 0;
  int64_t n = 0;
  for (int v = 0; v < ref.depth.rows; ++v)
    for (int u = 0; u < ref.depth.cols; ++u) {
      const double Z = ref.depth.at<float>(v, u);
      if (!(Z > 0)) continue;
      const Eigen::Vector3d X((u - c.cx) / c.fx * Z, (v - c.cy) / c.fy * Z, Z);
      const Eigen::Vector3d a = estimate * X, b = truth * X;
      if (a.z() <= 0 || b.z() <= 0) continue;
      const double du = c.fx * (a.x() / a.z() - b.x() / b.z()),
                   dv = c.fy * (a.y() / a.z() - b.y() / b.z());
      sum += du * du + dv * dv;
      ++n;
    }
  return n ? std::sqrt(sum / double(n)) : std::numeric_limits<double>::infinity();
}

// Exact synthetic pairs (no noise, exact depth): the estimate must put the reference's
// pixels within 1/100 px RMS of where the true motion puts them, an image-space bound
// independent of the scene's depth and of the motion; at these rooms' depths (1-4 m,
// f = 262 px at 320 px width) it is 0.04-0.15 mm sideways. Measured 0.0011-0.0024 px
// (0.009-0.021 mm, at most 0.0007 deg) for both objectives; the former bounds, 1 mm and
// 0.05 deg, allowed about 0.25 px at 1 m.
constexpr double kExactPairPx = 0.01;

struct SynthPair {
  pose::RgbdFrame ref, cur;
  geometry::Pose T_cur_ref;
};

SynthPair synth_pair(uint64_t seed, int i, int j, int W = 320, int H = 240, bool noise = false) {
  const Scene scene = generate_scene(seed);
  const RayCaster caster(scene);
  const auto poses = make_trajectory(scene, std::max(i, j) + 1, 30, seed);
  const auto cam = synthetic_camera(W, H);
  SensorOptions o;
  o.depth_noise = o.depth_holes = noise;
  o.rgb_noise = noise ? 2.0 : 0.0;
  const auto a = render(scene, caster, poses[i], cam, o, 1),
             b = render(scene, caster, poses[j], cam, o, 2);
  return {pose::RgbdFrame::from_bgr(a.rgb, noise ? a.depth : a.depth_true, cam),
          pose::RgbdFrame::from_bgr(b.rgb, noise ? b.depth : b.depth_true, cam),
          poses[j].inverse() * poses[i]};
}

pose::OdometryOptions with_objective(pose::Objective objective) {
  pose::OdometryOptions options;
  options.objective = objective;
  return options;
}

TEST(DenseOdometry, RecoversKnownSyntheticMotions) {
  for (const auto objective : {pose::Objective::kJoint, pose::Objective::kDvo}) {
    pose::DenseOdometry dvo(with_objective(objective));
    for (auto [seed, i, j] : {std::tuple<uint64_t, int, int>{1, 10, 11}, {2, 20, 22}, {3, 5, 8}}) {
      const auto p = synth_pair(seed, i, j);
      dvo.set_reference(p.ref);
      const auto r = dvo.track(p.cur);
      ASSERT_TRUE(r.success) << pose::describe(r, dvo.options());
      const auto e = errors(r.T_cur_ref, p.T_cur_ref);
      const double px = reprojection_rms_px(p.ref, r.T_cur_ref, p.T_cur_ref);
      std::printf(
          "%s, synthetic pair seed %lu (%d -> %d): %.3f mm, %.4f deg, %.4f px RMS, %d "
          "iterations, %d residuals\n",
          pose::to_string(objective), (unsigned long)seed, i, j, e.t_mm, e.r_deg, px, r.iterations,
          r.residuals);
      EXPECT_LT(px, kExactPairPx);
      EXPECT_GT(r.information.determinant(), 0);
      // The bound can fail: an estimate 0.5 mm off sideways (half the old bound) breaks it.
      geometry::Pose off = p.T_cur_ref;
      off.translation().x() += 0.0005;
      EXPECT_GT(reprojection_rms_px(p.ref, off, p.T_cur_ref), kExactPairPx);
    }
  }
}

// Frames of one grey: the photometric residual is zero and says nothing, so only the
// geometric term can move the pose. Both geometric residuals (and so their Jacobians)
// must find the motion alone; the point-to-plane one is the more exact here.
TEST(DenseOdometry, GeometricTermsAloneRecoverTheMotionOfTexturelessFrames) {
  auto p = synth_pair(7, 10, 12);
  p.ref.intensity.setTo(0.5);
  p.cur.intensity.setTo(0.5);
  for (const auto objective : {pose::Objective::kJoint, pose::Objective::kDvo}) {
    pose::DenseOdometry odometry(with_objective(objective));
    odometry.set_reference(p.ref);
    const auto r = odometry.track(p.cur);
    ASSERT_TRUE(r.success) << pose::describe(r, odometry.options());
    const auto e = errors(r.T_cur_ref, p.T_cur_ref);
    const auto moved = errors(geometry::Pose::Identity(), p.T_cur_ref);
    const double px = reprojection_rms_px(p.ref, r.T_cur_ref, p.T_cur_ref);
    const double moved_px = reprojection_rms_px(p.ref, geometry::Pose::Identity(), p.T_cur_ref);
    std::printf(
        "%s on textureless frames: %.3f mm, %.4f deg, %.4f px RMS (the motion: %.1f mm, %.2f "
        "deg, %.2f px)\n",
        pose::to_string(objective), e.t_mm, e.r_deg, px, moved.t_mm, moved.r_deg, moved_px);
    EXPECT_GT(moved_px, 1.0);  // a motion the geometry alone must find
    EXPECT_LT(px, kExactPairPx);
  }
}

// The geometric weight changes the estimate (it is used) and is refused when not positive.
TEST(DenseOdometry, GeometricWeightIsUsedAndChecked) {
  const auto p = synth_pair(6, 30, 32, 320, 240, true);
  geometry::Pose estimate[2];
  for (int k = 0; k < 2; ++k) {
    pose::OdometryOptions options;
    options.geometric_weight = k ? 4.0 : 1.0;
    pose::DenseOdometry odometry(options);
    odometry.set_reference(p.ref);
    const auto r = odometry.track(p.cur);
    ASSERT_TRUE(r.success) << pose::describe(r, odometry.options());
    estimate[k] = r.T_cur_ref;
    EXPECT_LT(errors(r.T_cur_ref, p.T_cur_ref).t_mm, 2.0);
  }
  EXPECT_GT(errors(estimate[0], estimate[1]).t_mm, 1e-4);
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    pose::OdometryOptions options;
    options.geometric_weight = bad;
    EXPECT_THROW(pose::DenseOdometry{options}, std::invalid_argument) << bad;
  }
}

TEST(DenseOdometry, IdentityForIdenticalFramesAndConvergenceFromAPerturbedStart) {
  const auto p = synth_pair(4, 12, 13);
  pose::DenseOdometry dvo;
  dvo.set_reference(p.ref);
  const auto same = dvo.track(p.ref);
  ASSERT_TRUE(same.success) << pose::describe(same, dvo.options());
  EXPECT_LT(reprojection_rms_px(p.ref, same.T_cur_ref, geometry::Pose::Identity()), kExactPairPx);
  // Start 3 cm and 2 degrees away from the truth.
  geometry::Pose start = p.T_cur_ref;
  start.translation() += Eigen::Vector3d(0.02, -0.015, 0.015);
  start.linear() =
      Eigen::AngleAxisd(2 * M_PI / 180, Eigen::Vector3d(0.3, 1, 0.2).normalized()) * start.linear();
  EXPECT_GT(reprojection_rms_px(p.ref, start, p.T_cur_ref), 10.0);
  const auto r = dvo.track(p.cur, start);
  ASSERT_TRUE(r.success) << pose::describe(r, dvo.options());
  EXPECT_LT(reprojection_rms_px(p.ref, r.T_cur_ref, p.T_cur_ref), kExactPairPx);
}

// The odometry's inner loop has an AVX2 + FMA build and a portable one: the same
// estimate up to rounding, both within the accuracy bound.
TEST(DenseOdometry, PortableAndAvx2LoopsAgree) {
  if (!cpu::simd_available()) GTEST_SKIP() << "this processor has no AVX2 + FMA";
  const auto p = synth_pair(6, 30, 32, 320, 240, true);
  geometry::Pose estimate[2];
  const bool saved = cpu::simd_enabled();
  for (const bool simd : {false, true}) {
    cpu::set_simd_enabled(simd);
    pose::DenseOdometry dvo;
    dvo.set_reference(p.ref);
    const auto r = dvo.track(p.cur);
    ASSERT_TRUE(r.success) << pose::describe(r, dvo.options());
    estimate[simd] = r.T_cur_ref;
    const auto e = errors(r.T_cur_ref, p.T_cur_ref);
    std::printf("%s loop: %.4f mm, %.5f deg\n", simd ? "AVX2" : "portable", e.t_mm, e.r_deg);
    EXPECT_LT(e.t_mm, 2.0);
    EXPECT_LT(e.r_deg, 0.1);
  }
  cpu::set_simd_enabled(saved);
  const auto d = errors(estimate[0], estimate[1]);
  EXPECT_LT(d.t_mm, 0.05);
  EXPECT_LT(d.r_deg, 0.002);
}

// Unsynchronised colour and depth (as a Kinect v1's): each frame's depth rendered at
// another instant of a constant-velocity motion than its colour image.
TEST(DenseOdometry, CompensatesTheDelayBetweenColourAndDepth) {
  const uint64_t seed = 5;
  const Scene scene = generate_scene(seed);
  const RayCaster caster(scene);
  const auto poses = make_trajectory(scene, 16, 30, seed);
  const auto cam = synthetic_camera(320, 240);
  const geometry::Pose T_cur_ref = poses[15].inverse() * poses[12];  // the pair's motion
  // The camera at the fraction s of the motion: T_world_cam(s) = pose_ref * F(s)^-1.
  auto camera_at = [&](double s) {
    const Eigen::AngleAxisd r(T_cur_ref.rotation());
    geometry::Pose F = geometry::Pose::Identity();
    F.linear() = Eigen::AngleAxisd(s * r.angle(), r.axis()).toRotationMatrix();
    F.translation() = s * T_cur_ref.translation();
    return geometry::Pose(poses[12] * F.inverse());
  };
  const double dt = 0.1, delay_ref = 0.03, delay_cur = -0.04;  // seconds
  SensorOptions o;
  o.depth_noise = o.depth_holes = false;
  o.rgb_noise = 0;
  auto frame = [&](double s, double delay, double time) {
    const auto colour = render(scene, caster, camera_at(s), cam, o, 1);
    const auto depth = render(scene, caster, camera_at(s + delay / dt), cam, o, 1);
    auto f = pose::RgbdFrame::from_bgr(colour.rgb, depth.depth_true, cam);
    f.time = time, f.depth_delay = delay;
    return f;
  };
  const auto ref = frame(0, delay_ref, 10.0), cur = frame(1, delay_cur, 10.0 + dt);
  std::printf("motion %.1f mm, %.2f deg in %.0f ms; depth %+.0f / %+.0f ms after colour\n",
              1e3 * T_cur_ref.translation().norm(),
              Eigen::AngleAxisd(T_cur_ref.rotation()).angle() * 180 / M_PI, 1e3 * dt,
              1e3 * delay_ref, 1e3 * delay_cur);
  pose::OdometryOptions options;
  options.max_delay_interval = 0.2;
  Errors e[2];
  for (const bool compensate : {true, false}) {
    options.compensate_depth_delay = compensate;
    pose::DenseOdometry dvo(options);
    dvo.set_reference(ref);
    const auto r = dvo.track(cur);
    ASSERT_TRUE(r.success) << pose::describe(r, dvo.options());
    e[compensate] = errors(r.T_cur_ref, T_cur_ref);
    std::printf("%s: %.3f mm, %.4f deg\n", compensate ? "compensated" : "not compensated",
                e[compensate].t_mm, e[compensate].r_deg);
  }
  // Measured 1.08 mm, 0.066 deg (DVO's objective: 0.74 mm, 0.067 deg, below): a little
  // above the synchronised pairs' bound, as the moved reference points sample the
  // intensity between pixels.
  EXPECT_LT(e[1].t_mm, 1.3);
  EXPECT_LT(e[1].r_deg, 0.1);
  EXPECT_GT(e[0].t_mm, 5 * e[1].t_mm);  // the delay matters at this speed
  EXPECT_GT(e[0].r_deg, 5 * e[1].r_deg);
  // Intervals above max_delay_interval are not compensated.
  options.compensate_depth_delay = true;
  options.max_delay_interval = 0.05;
  pose::DenseOdometry dvo(options);
  dvo.set_reference(ref);
  const auto r = dvo.track(cur);
  ASSERT_TRUE(r.success) << pose::describe(r, dvo.options());
  EXPECT_NEAR(errors(r.T_cur_ref, T_cur_ref).t_mm, e[0].t_mm, 1e-6);
  // The same with DVO's depth-difference residual.
  for (const bool compensate : {true, false}) {
    options = with_objective(pose::Objective::kDvo);
    options.max_delay_interval = 0.2;
    options.compensate_depth_delay = compensate;
    pose::DenseOdometry odometry(options);
    odometry.set_reference(ref);
    const auto result = odometry.track(cur);
    ASSERT_TRUE(result.success) << pose::describe(result, odometry.options());
    e[compensate] = errors(result.T_cur_ref, T_cur_ref);
    std::printf("dvo, %s: %.3f mm, %.4f deg\n", compensate ? "compensated" : "not compensated",
                e[compensate].t_mm, e[compensate].r_deg);
  }
  EXPECT_LT(e[1].t_mm, 1.0);
  EXPECT_LT(e[1].r_deg, 0.1);
  EXPECT_GT(e[0].t_mm, 5 * e[1].t_mm);
}

// synchronise_depth against the renderer: a depth map taken 40 ms after its colour image
// during a fast turn, moved back with the known motion, against the depth rendered at
// the colour instant.
TEST(DepthSync, MovesTheDepthToTheColourInstant) {
  const uint64_t seed = 5;
  const Scene scene = generate_scene(seed);
  const RayCaster caster(scene);
  const auto poses = make_trajectory(scene, 16, 30, seed);
  const auto cam = synthetic_camera(320, 240);
  // A turn of about 3 degrees in 0.1 s about the camera's vertical axis.
  geometry::Pose motion = geometry::Pose::Identity();
  motion.linear() = Eigen::AngleAxisd(3 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  motion.translation() = Eigen::Vector3d(0.01, 0, 0.005);
  const double dt = 0.1, delay = 0.04;
  auto camera_at = [&](double s) {
    return geometry::Pose(poses[8] * geometry::fraction_of(motion, s).inverse());
  };
  SensorOptions o;
  o.depth_noise = o.depth_holes = false;
  o.rgb_noise = 0;
  const auto colour = render(scene, caster, camera_at(0), cam, o, 1);
  const auto late = render(scene, caster, camera_at(delay / dt), cam, o, 1);
  auto frame = pose::RgbdFrame::from_bgr(colour.rgb, late.depth_true, cam);
  frame.depth_delay = delay;
  const auto synced = pose::synchronise_depth(frame, motion, dt);
  EXPECT_EQ(synced.depth_delay, 0);
  auto median_error = [&](const cv::Mat& depth) {
    std::vector<float> e;
    for (int v = 0; v < depth.rows; ++v)
      for (int u = 0; u < depth.cols; ++u) {
        const float z = depth.at<float>(v, u), truth = colour.depth_true.at<float>(v, u);
        if (z > 0 && truth > 0) e.push_back(std::abs(z - truth));
      }
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    return std::make_pair(e[e.size() / 2], double(e.size()) / (depth.rows * depth.cols));
  };
  const auto [before, before_valid] = median_error(frame.depth);
  const auto [after, after_valid] = median_error(synced.depth);
  std::printf(
      "median depth error %.2f mm unsynchronised, %.3f mm synchronised (%.0f%% of "
      "pixels kept)\n",
      1e3 * before, 1e3 * after, 100 * after_valid);
  EXPECT_GT(before, 0.005);
  EXPECT_LT(after, 0.1 * before);
  EXPECT_GT(after_valid, 0.85);  // forward warping leaves a few holes
  // Nothing to do without a delay.
  frame.depth_delay = 0;
  EXPECT_EQ(pose::synchronise_depth(frame, motion, dt).depth.data, frame.depth.data);
}

// The result's per-level statistics and terminations, against facts known without the
// solver: the pyramid a 320x240 frame gets, the iteration limits, bounds set below or
// above what a run measured (they do not change the descent, only its verdict).
TEST(DenseOdometry, ResultCarriesPerLevelStatisticsAndTheTermination) {
  const auto p = synth_pair(1, 10, 11);
  pose::DenseOdometry dvo;
  dvo.set_reference(p.ref);
  const auto r = dvo.track(p.cur);
  ASSERT_TRUE(r.success) << pose::describe(r, dvo.options());
  EXPECT_EQ(r.termination, pose::Termination::kTracked);
  EXPECT_STREQ(pose::to_string(r.termination), "tracked");
  EXPECT_EQ(pose::describe(r, dvo.options()), "");
  // 320x240 with the default 5 levels and min_level_size 20: 320, 160, 80 and 40 px wide
  // (20x15 is below 20), all used down to the 320-px level; coarse to fine.
  ASSERT_EQ(r.levels.size(), 4u);
  int iterations = 0;
  for (size_t i = 0; i < r.levels.size(); ++i) {
    const auto& level = r.levels[i];
    SCOPED_TRACE("level " + std::to_string(level.level));
    EXPECT_EQ(level.level, 3 - int(i));
    // max_iterations {4, 20, ...} counts from the finest level used.
    const int limit = level.level == 0 ? 4 : 20;
    EXPECT_GE(level.iterations, 1);
    EXPECT_LE(level.iterations, limit);
    if (level.termination == pose::LevelTermination::kMaxIterations) {
      EXPECT_EQ(level.iterations, limit);
    }
    EXPECT_NE(level.termination, pose::LevelTermination::kTooFewResiduals);
    EXPECT_NE(level.termination, pose::LevelTermination::kNonFiniteIncrement);
    EXPECT_GT(level.error, 0);
    // Finer levels have more points: four times the pixels of the next coarser level, of
    // which the finest two use one in two and one in four.
    if (i > 0) {
      EXPECT_GT(level.residuals, r.levels[i - 1].residuals);
    }
    iterations += level.iterations;
  }
  EXPECT_EQ(iterations, r.iterations);
  EXPECT_EQ(r.levels.back().residuals, r.residuals);
  EXPECT_EQ(r.levels.back().error, r.error);
  EXPECT_GT(r.reference_points, r.residuals);  // some points leave the image
  EXPECT_DOUBLE_EQ(r.valid_ratio, double(r.residuals) / r.reference_points);
  // From the identity, the jump is the motion itself.
  EXPECT_NEAR(r.jump_translation, p.T_cur_ref.translation().norm(), 1e-3);
  EXPECT_NEAR(r.jump_rotation_deg, Eigen::AngleAxisd(p.T_cur_ref.rotation()).angle() * 180 / M_PI,
              0.05);

  // One iteration per level: each stops at its limit.
  pose::OdometryOptions one_step;
  one_step.max_iterations = {1};
  pose::DenseOdometry short_dvo(one_step);
  short_dvo.set_reference(p.ref);
  const auto s1 = short_dvo.track(p.cur);
  ASSERT_EQ(s1.levels.size(), 4u);
  for (const auto& level : s1.levels) {
    EXPECT_EQ(level.iterations, 1) << "level " << level.level;
    EXPECT_EQ(level.termination, pose::LevelTermination::kMaxIterations)
        << "level " << level.level << ": " << pose::to_string(level.termination);
  }
  EXPECT_EQ(s1.iterations, 4);

  // Identical frames: the first increment is already below the precision at every level.
  const auto same = dvo.track(p.ref);
  ASSERT_TRUE(same.success) << pose::describe(same, dvo.options());
  ASSERT_EQ(same.levels.size(), 4u);
  for (const auto& level : same.levels) {
    EXPECT_EQ(level.iterations, 1) << "level " << level.level;
    EXPECT_EQ(level.termination, pose::LevelTermination::kIncrementBelowPrecision)
        << "level " << level.level << ": " << pose::to_string(level.termination);
  }

  // A minimum one above the residuals this pair gives: the same descent, now a failure.
  pose::OdometryOptions strict;
  strict.min_residuals = r.residuals + 1;
  ASSERT_LT(strict.min_residuals, r.reference_points);  // not refused before the descent
  pose::DenseOdometry strict_dvo(strict);
  strict_dvo.set_reference(p.ref);
  const auto few = strict_dvo.track(p.cur);
  EXPECT_FALSE(few.success);
  EXPECT_EQ(few.termination, pose::Termination::kTooFewResiduals);
  EXPECT_TRUE(few.T_cur_ref.matrix() == r.T_cur_ref.matrix());
  EXPECT_EQ(few.levels.size(), r.levels.size());
  EXPECT_EQ(few.iterations, r.iterations);
  EXPECT_EQ(pose::describe(few, strict), "too few valid residuals (" + std::to_string(r.residuals) +
                                             " < " + std::to_string(r.residuals + 1) + ")");

  // A translation bound at half this pair's motion: a jump, after the same descent.
  pose::OdometryOptions bounded;
  bounded.max_translation = 0.5 * p.T_cur_ref.translation().norm();
  pose::DenseOdometry bounded_dvo(bounded);
  bounded_dvo.set_reference(p.ref);
  const auto jump = bounded_dvo.track(p.cur);
  EXPECT_FALSE(jump.success);
  EXPECT_EQ(jump.termination, pose::Termination::kJump);
  EXPECT_TRUE(jump.T_cur_ref.matrix() == r.T_cur_ref.matrix());
  EXPECT_EQ(pose::describe(jump, bounded),
            "jump above the bound (" + std::to_string(r.jump_translation) + " m, " +
                std::to_string(r.jump_rotation_deg) + " deg from the initial estimate)");
}

// At 640x480 the descent stops at the 320-px level: level 0 gets no statistics.
TEST(DenseOdometry, LevelStatisticsOnlyForTheLevelsUsed) {
  const auto p = synth_pair(2, 20, 21, 640, 480);
  pose::DenseOdometry dvo;
  dvo.set_reference(p.ref);
  const auto r = dvo.track(p.cur);
  ASSERT_TRUE(r.success) << pose::describe(r, dvo.options());
  // 640, 320, 160, 80, 40 px wide: 5 levels, the finest used is level 1.
  ASSERT_EQ(r.levels.size(), 4u);
  for (size_t i = 0; i < r.levels.size(); ++i) EXPECT_EQ(r.levels[i].level, 4 - int(i));
  EXPECT_EQ(r.levels.back().residuals, r.residuals);
}

TEST(DenseOdometry, UnrelatedImagesFailWithAReasonAndBadInputIsRefused) {
  const auto a = synth_pair(5, 3, 4), b = synth_pair(9, 40, 41);
  pose::DenseOdometry dvo;
  dvo.set_reference(a.ref);
  const auto r = dvo.track(b.cur);
  // Either detected as a failure, or at least not reported as a confident small motion.
  if (r.success) {
    EXPECT_GT(r.error, 2 * dvo.track(a.cur).error)
        << "an unrelated frame looked like a good alignment";
  } else {
    // Found after the descent over every level: a jump or too few residuals.
    EXPECT_TRUE(r.termination == pose::Termination::kJump ||
                r.termination == pose::Termination::kTooFewResiduals ||
                r.termination == pose::Termination::kDiverged)
        << pose::to_string(r.termination);
    EXPECT_EQ(r.levels.size(), 4u);
    EXPECT_FALSE(pose::describe(r, dvo.options()).empty());
  }
  std::printf("unrelated frames: %s\n",
              r.success ? "tracked" : pose::describe(r, dvo.options()).c_str());
  const auto cam = synthetic_camera(320, 240);
  cv::Mat bgr(240, 320, CV_8UC3, cv::Scalar(50, 50, 50));
  // A frame without any depth is valid input (mvcnet-track counts it), and tracking
  // against it fails for want of reference points.
  {
    const auto empty =
        pose::RgbdFrame::from_bgr(bgr, cv::Mat(240, 320, CV_32F, cv::Scalar(0)), cam);
    EXPECT_EQ(cv::countNonZero(empty.depth), 0);
    pose::DenseOdometry none;
    none.set_reference(empty);
    const auto r0 = none.track(a.cur);
    EXPECT_FALSE(r0.success);
    EXPECT_EQ(r0.termination, pose::Termination::kTooFewReferencePoints);
  }
  EXPECT_THROW(pose::RgbdFrame::from_bgr(bgr, cv::Mat(200, 320, CV_32F, cv::Scalar(1)), cam),
               std::invalid_argument);
  cv::Mat nan_depth(240, 320, CV_32F, cv::Scalar(std::nanf("")));
  nan_depth.at<float>(5, 5) = 1.0f;
  const auto f = pose::RgbdFrame::from_bgr(bgr, nan_depth, cam);  // NaN becomes missing
  EXPECT_EQ(f.depth.at<float>(0, 0), 0.0f);
  pose::DenseOdometry fresh;
  EXPECT_THROW(fresh.track(f), std::logic_error);
  fresh.set_reference(f);
  const auto few = fresh.track(f);
  EXPECT_FALSE(few.success);
  const std::string few_text = pose::describe(few, fresh.options());
  EXPECT_NE(few_text.find("too few"), std::string::npos) << few_text;
  // One pixel with depth: refused before any level is aligned.
  EXPECT_EQ(few.termination, pose::Termination::kTooFewReferencePoints);
  EXPECT_LE(few.reference_points, 1);
  EXPECT_EQ(few_text,
            "too few reference pixels with depth (" + std::to_string(few.reference_points) + ")");
  EXPECT_TRUE(few.levels.empty());
  EXPECT_EQ(few.iterations, 0);
  // Timestamps that cannot be used are refused, naming the fields.
  auto bad = a.cur;
  bad.depth_delay = std::nan("");
  dvo.set_reference(a.ref);
  try {
    dvo.track(bad);
    ADD_FAILURE() << "accepted a NaN depth delay";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'depth_delay'"), std::string::npos) << e.what();
  }
  bad.depth_delay = 0, bad.time = std::numeric_limits<double>::infinity();
  EXPECT_THROW(dvo.set_reference(bad), std::invalid_argument);
}

}  // namespace
}  // namespace mvcnet::test
