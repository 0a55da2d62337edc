#include "mvcnet/pose/keyframe_graph.h"

#include "mvcnet/pose/depth_sync.h"

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <stdexcept>

namespace mvcnet::pose {
namespace {

// The covariance a failed frame pair (its motion carried over from the pair before)
// adds to a chain: 10 cm and 10 degrees standard deviation per axis. This project's
// choice: far above any successful pair's, so such a chain weighs little.
constexpr double kFailedPairSigmaTranslation = 0.1;               // metres
constexpr double kFailedPairSigmaRotation = 10.0 * M_PI / 180.0;  // radians
// Synchronised keyframes kept for reuse (a keyframe is aligned with its loop candidates
// and its neighbours): bounds the memory on long sequences. This project's choice.
constexpr size_t kSynchronisedKept = 16;

// Inverse of a symmetric positive semi-definite matrix by its eigenvalues, those below
// kRelativeEigenvalueFloor x the largest raised to it, and symmetric to the last bit: a
// chain with a nearly singular pair (a plane seen head-on) stays a valid information
// matrix. This project's choice of floor.
constexpr double kRelativeEigenvalueFloor = 1e-12;
Matrix6d symmetric_inverse(const Matrix6d& m) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(0.5 * (m + m.transpose()));
  const double floor = std::max(eigen.eigenvalues().maxCoeff(), 0.0) * kRelativeEigenvalueFloor;
  const Eigen::Matrix<double, 6, 1> inverse =
      eigen.eigenvalues().cwiseMax(floor > 0 ? floor : 1.0).cwiseInverse();
  const Matrix6d result = eigen.eigenvectors() * inverse.asDiagonal() * eigen.eigenvectors().transpose();
  return 0.5 * (result + result.transpose());
}

Matrix6d failed_pair_covariance() {
  Matrix6d covariance = Matrix6d::Zero();
  covariance.diagonal() << Eigen::Vector3d::Constant(std::pow(kFailedPairSigmaTranslation, 2)),
      Eigen::Vector3d::Constant(std::pow(kFailedPairSigmaRotation, 2));
  return covariance;
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Ad(T) for twists (v, w): exp(Ad(T) d) = T exp(d) T^-1.
Matrix6d adjoint(const geometry::Pose& T) {
  Matrix6d A = Matrix6d::Zero();
  const Eigen::Matrix3d R = T.rotation();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = skew(T.translation()) * R;
  A.bottomRightCorner<3, 3>() = R;
  return A;
}

double rotation_deg(const geometry::Pose& T) {
  return Eigen::AngleAxisd(T.rotation()).angle() * 180 / M_PI;
}

}  // namespace

const char* to_string(EdgeSource source) {
  switch (source) {
    case EdgeSource::kAligned:
      return "aligned";
    case EdgeSource::kChained:
      return "chained";
    case EdgeSource::kLoop:
      return "loop";
  }
  return "unknown edge source";
}

Matrix6d chained_information(const std::vector<geometry::Pose>& chained,
                             const std::vector<Matrix6d>& pair_information, int from, int to) {
  if (from < 0 || to >= int(chained.size()) || from >= to ||
      pair_information.size() != chained.size())
    throw std::invalid_argument(
        "chained_information: needs 0 <= from < to < frames and one "
        "information matrix per frame");
  // T_to_from = M_to ... M_(from+1), M_k = T_k,k-1. Perturbing M_k by exp(d_k) on the
  // right moves the product by exp(Ad(B^-1) d_k), B = T_(k-1),from.
  Matrix6d covariance = Matrix6d::Zero();
  for (int k = from + 1; k <= to; ++k) {
    const Matrix6d& information = pair_information[k];
    const Matrix6d pair_covariance = information.isZero(0) || !information.allFinite()
                                         ? failed_pair_covariance()
                                         : symmetric_inverse(information);
    const geometry::Pose B_inverse = chained[from].inverse() * chained[k - 1];
    const Matrix6d A = adjoint(B_inverse);
    covariance += A * pair_covariance * A.transpose();
  }
  return symmetric_inverse(covariance);
}

std::vector<geometry::Pose> apply_keyframe_poses(const std::vector<geometry::Pose>& chained,
                                                 const std::vector<int>& keyframes,
                                                 const std::vector<geometry::Pose>& T_world_key) {
  if (keyframes.size() != T_world_key.size())
    throw std::invalid_argument("apply_keyframe_poses: one pose per keyframe is needed");
  if (keyframes.empty()) return chained;
  std::vector<geometry::Pose> moved(chained.size());
  for (int i = 0; i < int(chained.size()); ++i) {
    size_t nearest = 0;
    for (size_t k = 1; k < keyframes.size(); ++k)
      if (std::abs(keyframes[k] - i) < std::abs(keyframes[nearest] - i)) nearest = k;
    const int key = keyframes[nearest];
    moved[i] = T_world_key[nearest] * chained[key].inverse() * chained[i];
  }
  return moved;
}

KeyframeGraph build_keyframe_graph(const std::function<RgbdFrame(int)>& frame,
                                   std::vector<int> keyframes, const std::vector<double>& times,
                                   const std::vector<geometry::Pose>& chained,
                                   const std::vector<Matrix6d>& pair_information,
                                   const GraphOptions& options,
                                   const OdometryOptions& odometry_options) {
  std::sort(keyframes.begin(), keyframes.end());
  keyframes.erase(std::unique(keyframes.begin(), keyframes.end()), keyframes.end());
  for (const int k : keyframes)
    if (k < 0 || k >= int(chained.size()))
      throw std::invalid_argument("build_keyframe_graph: keyframe " + std::to_string(k) +
                                  " is not a frame of the trajectory");
  if (times.size() != chained.size() || pair_information.size() != chained.size())
    throw std::invalid_argument(
        "build_keyframe_graph: needs one time and one information matrix per frame");
  KeyframeGraph graph;
  graph.keyframes = keyframes;
  for (const int k : keyframes) graph.T_world_key_chained.push_back(chained[k]);
  const auto& initial = graph.T_world_key_chained;

  // Keyframes are too far apart for the odometry's own depth-delay compensation (it
  // takes the velocity from the pair): each keyframe's depth is moved to its colour
  // instant with the chained motion to its neighbour; the last kSynchronisedKept are kept.
  std::map<int, RgbdFrame> synchronised;
  std::deque<int> synchronised_order;
  auto keyframe = [&](int position) -> RgbdFrame {
    auto found = synchronised.find(position);
    if (found != synchronised.end()) return found->second;
    const int k = keyframes[position];
    RgbdFrame f = frame(k);
    const int neighbour = k + 1 < int(chained.size()) ? k + 1 : k - 1;
    if (odometry_options.compensate_depth_delay && f.depth_delay != 0 && neighbour >= 0) {
      const double interval = times[neighbour] - times[k];
      if (std::abs(interval) <= odometry_options.max_delay_interval)
        f = synchronise_depth(f, chained[neighbour].inverse() * chained[k], interval);
    }
    synchronised.emplace(position, f);
    synchronised_order.push_back(position);
    if (synchronised_order.size() > kSynchronisedKept) {
      synchronised.erase(synchronised_order.front());
      synchronised_order.pop_front();
    }
    return f;
  };
  DenseOdometry odometry(odometry_options);
  // Aligns keyframe `current` to keyframe `reference` (positions in `keyframes`) from the
  // chained estimate; true when it passes the checks.
  // Verified by the reverse alignment: both must succeed with enough overlap and agree
  // (forward-backward consistency; a biased or wrong alignment rarely repeats itself the
  // other way round).
  auto align = [&](int reference, int current, KeyframeEdge& out) {
    const geometry::Pose start = initial[current].inverse() * initial[reference];
    odometry.set_reference(keyframe(reference));
    const OdometryResult r = odometry.track(keyframe(current), start);
    if (!r.success || r.valid_ratio < options.min_valid_ratio) return false;
    odometry.set_reference(keyframe(current));
    const OdometryResult back = odometry.track(keyframe(reference), r.T_cur_ref.inverse());
    if (!back.success || back.valid_ratio < options.min_valid_ratio) return false;
    const geometry::Pose disagreement = back.T_cur_ref * r.T_cur_ref;
    if (disagreement.translation().norm() > options.max_disagreement ||
        rotation_deg(disagreement) > options.max_disagreement_deg)
      return false;
    out.edge = {reference, current, r.T_cur_ref, r.information};
    out.valid_ratio = r.valid_ratio;
    return true;
  };
  for (int j = 1; j < int(keyframes.size()); ++j) {
    KeyframeEdge edge;
    if (options.align_consecutive && align(j - 1, j, edge)) {
      edge.source = EdgeSource::kAligned;
    } else {
      edge.edge = {j - 1, j, initial[j].inverse() * initial[j - 1],
                   chained_information(chained, pair_information, keyframes[j - 1], keyframes[j])};
      edge.source = EdgeSource::kChained;
      edge.valid_ratio = 0;
    }
    graph.edges.push_back(edge);
    // Loop candidates: earlier keyframes near this one by the chained estimate.
    std::vector<std::pair<double, int>> near;
    for (int i = 0; i + 1 < j; ++i) {
      if (times[keyframes[j]] - times[keyframes[i]] < options.loop_min_seconds) continue;
      const geometry::Pose T_i_j = initial[i].inverse() * initial[j];
      if (T_i_j.translation().norm() <= options.loop_max_distance &&
          rotation_deg(T_i_j) <= options.loop_max_angle_deg)
        near.push_back({T_i_j.translation().norm(), i});
    }
    std::sort(near.begin(), near.end());
    if (int(near.size()) > options.loop_candidates) near.resize(options.loop_candidates);
    for (const auto& [distance, i] : near) {
      ++graph.loop_candidates;
      KeyframeEdge loop;
      if (align(i, j, loop)) {
        loop.source = EdgeSource::kLoop;
        graph.edges.push_back(loop);
      } else {
        ++graph.loops_rejected;
      }
    }
  }
  std::vector<PoseGraphEdge> edges;
  for (const auto& e : graph.edges) edges.push_back(e.edge);
  graph.result = optimize_pose_graph(initial, edges, {options.max_iterations});
  return graph;
}

}  // namespace mvcnet::pose
