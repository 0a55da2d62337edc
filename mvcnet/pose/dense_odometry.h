// Dense RGB-D visual odometry after Kerl, Sturm and Cremers (IROS 2013): photometric
// and geometric residuals between a reference and a current RGB-D frame, robust
// bivariate t-distribution weights, Gauss-Newton on SE(3) over an image pyramid.
// Two geometric residuals (OdometryOptions::objective): DVO's depth difference, or
// the point-to-plane distance of KinectFusion / ElasticFusion's ICP with projective
// association (the joint objective).
//
// Formulation: inverse compositional. The photometric Jacobians are computed once per
// reference frame and level (reference image gradients), so iterations, and every frame
// tracked against the same reference, reuse them; the geometric one is built at the
// current warp. Each iteration is one parallel pass over the points: residuals, t
// weights under the scale from the previous iteration, normal equations, the robust
// cost sum (nu + k) m / (nu + m) (m: squared Mahalanobis norm under the level's first
// scale, k: residuals per point) and the weighted moment the scale is re-estimated
// from. The increment xi of the reference-side warp updates
// T_cur_ref <- T_cur_ref * exp(xi)^-1, kept only if the cost decreases.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/geometry/se3.h"

namespace mvcnet::pose {

// The geometric residual beside the photometric one r_I = I_cur(pi(T p)) - I_ref(p).
enum class Objective {
  // DVO (Kerl et al. 2013): the depth difference r_Z = Z_cur(pi(T p)) - (T p)_z.
  kDvo,
  // Point to plane: r_G = n_ref . (T^-1 q - p), with n_ref the reference normal at p
  // (from the depth pyramid) and q the current depth's point where T p projects
  // (projective association, as KinectFusion / ElasticFusion's ICP does, the roles of
  // the two frames swapped so that the normals are the reference's, computed once).
  kJoint,
};

struct OdometryOptions {
  Objective objective = Objective::kJoint;
  // The geometric residual's weight relative to the t-distribution's maximum-likelihood
  // weighting: the point's inverse scale S^-1 becomes D S^-1 D with D = diag(1,
  // sqrt(geometric_weight)), the scale S itself still estimated from the raw residuals.
  // 1 = the t-distribution alone. ElasticFusion weighs ICP 10:1 over RGB, but in raw
  // units (metres against 0..255 intensities), which the estimated scale replaces here.
  double geometric_weight = 1.0;
  int levels = 5;  // pyramid levels (level 0 = input resolution; 5 reach 40x30 from 640x480)
  // Per level used, from the finest one the descent stops at (see finest_level) to the
  // coarsest; the last entry repeats. 4 at the finest: later iterations there fitted
  // noise (RPE on the synthetic sequence 0.80 -> 0.69 mm) and cost a fifth of the time.
  std::vector<int> max_iterations{4, 20, 20, 20, 20};
  double precision = 1e-5;  // stop a level when the increment's norm falls below this
  double nu = 5.0;          // degrees of freedom of the t-distribution
  double min_depth = 0.2, max_depth = 6.0;  // metres: reference points used
  double occlusion_ratio = 0.1;  // drop a residual when the current depth is this much nearer
  bool use_depth = true;         // geometric residual on (photometric only when false)
  int min_residuals = 200;       // fewer valid residuals at the finest level: failure
  // An alignment that moves further than this from its initial estimate fails ("jump").
  double max_translation = 0.3, max_rotation_deg = 20;
  int min_level_size = 20;  // coarser levels are skipped when smaller than this (pixels)
  // Where the coarse-to-fine descent stops: -1 = the first level at most 320 px wide (so
  // 640x480 input is aligned at 320x240, as DVO does; finer levels cost 4x and gained
  // nothing on the TUM frames), 0 = full resolution.
  int finest_level = -1;
  // One pixel in k is used, spread evenly (2: a checkerboard, 1: all), per level used from
  // the finest (the last entry repeats). The two finest levels dominate the time: 4 and
  // 2 cost no accuracy on the TUM and synthetic sequences (docs/design.md, Pose) and more than
  // halved the time.
  std::vector<int> subsample{4, 2, 1};
  // Kinect v1 colour and depth streams are not synchronised (TUM fr1: depth 12-20 ms
  // before or after the colour). When both frames carry times and a depth delay, each
  // depth map is moved to its colour instant with the pair's mean velocity (from the
  // current estimate, at every level), for pairs at most max_delay_interval seconds
  // apart (longer intervals say little about the velocity at either frame).
  bool compensate_depth_delay = true;
  double max_delay_interval = 0.1;
};

// One RGB-D frame: intensity CV_32F in [0, 1], depth CV_32F metres (0 = missing).
struct RgbdFrame {
  cv::Mat intensity, depth;
  geometry::Pinhole camera;
  double time = 0;         // seconds, of the colour image
  double depth_delay = 0;  // seconds from the colour image to the depth image (0 = in sync)
  // From an 8-bit BGR image and metric depth; validates sizes (errors name the argument).
  // Non-finite and negative depth is missing; a frame with no depth at all is valid
  // input: tracking against it fails (too few points), and mvcnet-track counts it.
  static RgbdFrame from_bgr(const cv::Mat& bgr, const cv::Mat& depth,
                            const geometry::Pinhole& camera);
};

// How track() ended (the result's `termination`); only kTracked is a success. The
// failures are checked in this order after the last level: kDiverged, kTooFewResiduals,
// kJump; kTooFewReferencePoints returns before any iteration.
enum class Termination {
  kNotTracked,             // default-constructed: no track() call produced this result
  kTracked,                // success
  kTooFewReferencePoints,  // the reference has fewer points with depth than min_residuals
  kDiverged,               // the pose became non-finite
  kTooFewResiduals,        // fewer valid residuals than min_residuals at the finest level
  kJump,  // moved further than max_translation or max_rotation_deg from the initial estimate
};

// How one pyramid level's Gauss-Newton iterations ended (dvo_slam's
// DenseTracker::TerminationCriteria, plus a non-finite increment).
enum class LevelTermination {
  kIncrementBelowPrecision,  // a step's increment was below `precision`: converged
  kMaxIterations,            // the level's max_iterations were taken
  kCostIncreased,            // the last step raised the robust cost: undone
  kTooFewResiduals,          // fewer than 6 valid residuals: no step
  kNonFiniteIncrement,       // the normal equations gave a non-finite increment
};

// The text used in logs: "tracked", "too few valid residuals", "jump above the bound", ...
const char* to_string(Termination termination);
const char* to_string(LevelTermination termination);
const char* to_string(Objective objective);  // "dvo", "joint" (the config's names)

// One pyramid level as track() left it (dvo_slam's DenseTracker::LevelStats).
struct LevelStats {
  int level = 0;       // pyramid level (0 = input resolution)
  int iterations = 0;  // steps taken; a step undone (kCostIncreased) is not counted
  // Of the last iteration counted, i.e. at the pose that iteration stepped from (0 when
  // none was): mean robust cost (as OdometryResult::error) and valid residuals.
  double error = 0;
  int residuals = 0;
  LevelTermination termination = LevelTermination::kMaxIterations;
};

struct OdometryResult {
  bool success = false;  // termination == Termination::kTracked
  Termination termination = Termination::kNotTracked;
  geometry::Pose T_cur_ref =
      geometry::Pose::Identity();  // maps reference points into the current camera
  Eigen::Matrix<double, 6, 6> information =
      Eigen::Matrix<double, 6, 6>::Zero();  // of the twist (v, w)
  int residuals = 0;                        // valid residuals at the finest level
  int reference_points = 0;                 // the reference's points with depth there
  double valid_ratio = 0;                   // residuals / reference_points
  double error = 0;                         // final mean weighted error
  int iterations = 0;                       // over all levels
  // How far the alignment moved from its initial estimate (the jump test's quantities;
  // not computed when too few reference points end track() early).
  double jump_translation = 0, jump_rotation_deg = 0;  // metres, degrees
  // One entry per pyramid level used, coarse to fine (the order of the descent): the
  // last is the finest level, whose residuals and error are the ones above.
  std::vector<LevelStats> levels;
};

// The failure as logged, to_string(termination) with its numbers, e.g. "too few valid
// residuals (153 < 200)" (min_residuals taken from `options`); empty on success.
std::string describe(const OdometryResult& result, const OdometryOptions& options);

class ReferenceFrame;  // precomputed pyramid and Jacobians
struct PyramidCache;   // the last tracked frame's pyramid

class DenseOdometry {
 public:
  explicit DenseOdometry(OdometryOptions options = {});
  ~DenseOdometry();
  // Precomputes the reference's pyramid, points and Jacobians; later track() calls
  // align against it. Frames are treated as immutable: the pyramid of the frame last
  // passed to track() is kept, and reused when that same frame (same buffers) becomes
  // the reference, as in frame-to-frame tracking.
  void set_reference(const RgbdFrame& reference);
  // T_cur_ref starting from `initial` (e.g. the neighbour's estimate).
  OdometryResult track(const RgbdFrame& current,
                       const geometry::Pose& initial = geometry::Pose::Identity());
  const OdometryOptions& options() const { return options_; }

 private:
  int finest_level(size_t level_count, int width) const;
  double reference_time_ = 0, reference_delay_ = 0;
  OdometryOptions options_;
  std::unique_ptr<ReferenceFrame> reference_;
  std::unique_ptr<PyramidCache> cache_;
};

}  // namespace mvcnet::pose
