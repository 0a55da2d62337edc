// The keyframe pose graph: the optimiser against analytic answers, the chained
// information against finite differences, and the graph of a tracked synthetic loop
// with drift injected into its chained odometry against the true poses.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <random>

#include "../common/synthetic_world.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/pose/keyframe_graph.h"
#include "mvcnet/pose/pose_graph.h"
#include "mvcnet/pose/track_dataset.h"

namespace mvcnet::test {
namespace {

using pose::Matrix6d;

geometry::Pose make_pose(const Eigen::Vector3d& t, double angle, const Eigen::Vector3d& axis) {
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

struct PoseError {
  double t, r_deg;
};
PoseError error_between(const geometry::Pose& a, const geometry::Pose& b) {
  const geometry::Pose d = a.inverse() * b;
  return {d.translation().norm(), Eigen::AngleAxisd(d.rotation()).angle() * 180 / M_PI};
}

// The edge a perfect odometry would measure between two world poses.
pose::PoseGraphEdge exact_edge(const std::vector<geometry::Pose>& truth, int reference, int current,
                               double information) {
  return {reference, current, truth[current].inverse() * truth[reference],
          Matrix6d::Identity() * information};
}

// Keyframes on a circle of 2 m, the camera turning with it: a loop.
std::vector<geometry::Pose> circle(int n) {
  std::vector<geometry::Pose> poses;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    poses.push_back(make_pose({2 * std::cos(a), 2 * std::sin(a), 0.1 * std::sin(3 * a)}, a,
                              Eigen::Vector3d(0.1, 0.2, 1)));
  }
  return poses;
}

TEST(PoseGraph, OneEdgePlacesTheSecondKeyframeExactly) {
  const std::vector<geometry::Pose> truth{make_pose({0.5, -0.2, 1}, 0.3, {1, 0, 0}),
                                          make_pose({0.9, 0.1, 1.2}, 0.8, {0.2, 1, 0.3})};
  const std::vector<geometry::Pose> start{truth[0], geometry::Pose::Identity()};
  const auto r = pose::optimize_pose_graph(start, {exact_edge(truth, 0, 1, 100)});
  EXPECT_EQ(r.termination, pose::PoseGraphTermination::kConverged) << r.report;
  EXPECT_TRUE(r.T_world_key[0].isApprox(truth[0], 1e-12));  // the gauge is held
  const auto e = error_between(r.T_world_key[1], truth[1]);
  EXPECT_LT(e.t, 1e-8);
  EXPECT_LT(e.r_deg, 1e-6);
  EXPECT_LT(r.final_cost, 1e-12);
  EXPECT_GT(r.initial_cost, 1.0);
}

// Two translations measured for one pair, information a and b along x: the weighted
// mean (a x1 + b x2) / (a + b), exactly, since the error is linear in the translation.
TEST(PoseGraph, ConflictingEdgesGiveTheInformationWeightedMean) {
  const std::vector<geometry::Pose> start{geometry::Pose::Identity(), geometry::Pose::Identity()};
  auto edge = [](double x, double information) {
    pose::PoseGraphEdge e;
    e.reference = 0, e.current = 1;
    // T_cur_ref for a camera moved by +x: points move by -x.
    e.T_cur_ref = make_pose({-x, 0, 0}, 0, {0, 0, 1});
    e.information = Matrix6d::Identity() * 1e6;
    e.information(0, 0) = information;
    return e;
  };
  const auto r = pose::optimize_pose_graph(start, {edge(0.10, 1.0), edge(0.40, 3.0)});
  EXPECT_NEAR(r.T_world_key[1].translation().x(), (1.0 * 0.10 + 3.0 * 0.40) / 4.0, 1e-8);
  EXPECT_NEAR(r.T_world_key[1].translation().y(), 0, 1e-8);
  // The remaining cost: a (x - x1)^2 + b (x - x2)^2 at the mean.
  const double x = 0.325;
  EXPECT_NEAR(r.final_cost, 1.0 * std::pow(x - 0.10, 2) + 3.0 * std::pow(x - 0.40, 2), 1e-8);
}

TEST(PoseGraph, ConsistentEdgesRecoverTheTruthFromAPerturbedStart) {
  const auto truth = circle(8);
  std::mt19937 random(5);
  std::normal_distribution<double> noise(0, 1);
  std::vector<geometry::Pose> start = truth;
  for (size_t k = 1; k < start.size(); ++k)
    start[k] =
        start[k] * make_pose({0.05 * noise(random), 0.05 * noise(random), 0.05 * noise(random)},
                             0.05, {noise(random), noise(random), noise(random)});
  std::vector<pose::PoseGraphEdge> edges;
  for (int k = 1; k < 8; ++k) edges.push_back(exact_edge(truth, k - 1, k, 100));
  edges.push_back(exact_edge(truth, 7, 0, 100));  // closes the loop
  const auto r = pose::optimize_pose_graph(start, edges);
  EXPECT_EQ(r.termination, pose::PoseGraphTermination::kConverged) << r.report;
  for (size_t k = 0; k < truth.size(); ++k) {
    const auto e = error_between(r.T_world_key[k], truth[k]);
    EXPECT_LT(e.t, 1e-6) << k;
    EXPECT_LT(e.r_deg, 1e-4) << k;
  }
}

// Odometry with a bias (each consecutive edge 2 cm and 1 degree off, so the chain ends
// 26 cm and 7 degrees away) and loop edges that see the truth with 100x the
// information: the optimum lies within a few millimetres of the true poses.
TEST(PoseGraph, LoopEdgesRemoveInjectedDrift) {
  const auto truth = circle(8);
  const geometry::Pose bias = make_pose({0.02, 0, 0}, M_PI / 180, {0, 0, 1});
  std::vector<pose::PoseGraphEdge> edges;
  std::vector<geometry::Pose> chained{truth[0]};
  for (int k = 1; k < 8; ++k) {
    auto e = exact_edge(truth, k - 1, k, 1);
    e.T_cur_ref = bias * e.T_cur_ref;
    edges.push_back(e);
    chained.push_back(chained.back() * e.T_cur_ref.inverse());
  }
  const auto drift = error_between(chained.back(), truth.back());
  EXPECT_GT(drift.t, 0.1);
  for (int k = 2; k < 8; ++k) edges.push_back(exact_edge(truth, k - 2, k, 100));
  edges.push_back(exact_edge(truth, 7, 0, 100));
  const auto r = pose::optimize_pose_graph(chained, edges);
  EXPECT_EQ(r.termination, pose::PoseGraphTermination::kConverged) << r.report;
  double worst_t = 0, worst_r = 0;
  for (size_t k = 0; k < truth.size(); ++k) {
    const auto e = error_between(r.T_world_key[k], truth[k]);
    worst_t = std::max(worst_t, e.t), worst_r = std::max(worst_r, e.r_deg);
  }
  std::printf("drift %.1f mm / %.2f deg; after the graph: worst %.2f mm / %.3f deg\n",
              1e3 * drift.t, drift.r_deg, 1e3 * worst_t, worst_r);
  EXPECT_LT(worst_t, 0.005);
  EXPECT_LT(worst_r, 0.2);
  EXPECT_LT(r.final_cost, r.initial_cost);
}

// The edge error is the measurement's right perturbation, the convention of the
// odometry's information matrix: with T_cur_ref = T_meas exp(d) at rotated poses the
// error is d (to first order), not the left perturbation Ad(T_meas) d.
TEST(PoseGraph, EdgeErrorIsTheRightPerturbationOfTheMeasurement) {
  const geometry::Pose T_world_ref = make_pose({0.4, -1, 2}, 0.9, {1, 2, 3});
  const geometry::Pose T_meas = make_pose({0.1, 0.2, -0.05}, 0.3, {0, 1, 0.4});
  Eigen::Matrix<double, 6, 1> d;
  d << 1e-4, -2e-4, 3e-4, 2e-4, -1e-4, 1.5e-4;
  const geometry::Pose T_cur_ref = T_meas * make_pose(d.head<3>(), d.tail<3>().norm(), d.tail<3>());
  const geometry::Pose T_world_cur = T_world_ref * T_cur_ref.inverse();
  const pose::PoseGraphEdge edge{0, 1, T_meas, Matrix6d::Identity()};
  const auto e = pose::edge_error(edge, T_world_ref, T_world_cur);
  EXPECT_LT((e - d).norm(), 1e-7) << e.transpose();
  const Eigen::Matrix3d R = T_meas.rotation();
  Eigen::Matrix<double, 6, 1> left;
  left << R * d.head<3>() + T_meas.translation().cross(R * d.tail<3>()), R * d.tail<3>();
  EXPECT_GT((e - left).norm(), 1e-5);
}

TEST(PoseGraph, BadEdgesAreRefusedNamingTheEdge) {
  const std::vector<geometry::Pose> start(3, geometry::Pose::Identity());
  auto expect_refused = [&](const pose::PoseGraphEdge& edge, const std::string& needle) {
    try {
      pose::optimize_pose_graph(start, {exact_edge(start, 0, 1, 1), edge});
      ADD_FAILURE() << "accepted, expected " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("edge 1"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_refused(exact_edge(start, 0, 3, 1), "indices");
  expect_refused(exact_edge(start, 2, 2, 1), "indices");
  auto negative = exact_edge(start, 1, 2, 1);
  negative.information(2, 2) = -1;
  expect_refused(negative, "positive semi-definite");
  auto asymmetric = exact_edge(start, 1, 2, 1);
  asymmetric.information(0, 1) = 0.5;
  expect_refused(asymmetric, "symmetric");
  auto scaled = exact_edge(start, 1, 2, 1);
  scaled.T_cur_ref.linear() *= 2;
  expect_refused(scaled, "rigid");
}

// The chained covariance against finite differences: perturb each pair's motion along
// each axis and read the change of the chained relative pose.
TEST(KeyframeGraph, ChainedInformationMatchesFiniteDifferences) {
  std::vector<geometry::Pose> chained{geometry::Pose::Identity()};
  std::vector<geometry::Pose> motions{geometry::Pose::Identity()};  // M_k = T_k,k-1
  std::vector<Matrix6d> information{Matrix6d::Zero()};
  std::mt19937 random(3);
  std::normal_distribution<double> noise(0, 1);
  for (int k = 1; k < 5; ++k) {
    motions.push_back(make_pose({0.3 * noise(random), 0.1, 0.05 * noise(random)},
                                0.2 + 0.1 * noise(random), {noise(random), 1, noise(random)}));
    chained.push_back(chained.back() * motions.back().inverse());
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Random();
    information.push_back(A * A.transpose() * 1e3 + Matrix6d::Identity() * 10);
  }
  information[3] = Matrix6d::Zero();  // a failed pair
  const int from = 1, to = 4;
  // log of a small rigid transform to first order: (t, angle-axis).
  auto twist = [](const geometry::Pose& T) {
    Eigen::Matrix<double, 6, 1> d;
    const Eigen::AngleAxisd aa(T.rotation());
    d << T.translation(), aa.angle() * aa.axis();
    return d;
  };
  auto exp_small = [](const Eigen::Matrix<double, 6, 1>& d) {
    geometry::Pose T = geometry::Pose::Identity();
    const double angle = d.tail<3>().norm();
    if (angle > 0) T.linear() = Eigen::AngleAxisd(angle, d.tail<3>() / angle).toRotationMatrix();
    T.translation() = d.head<3>();
    return T;
  };
  auto relative = [&](const std::vector<geometry::Pose>& m) {
    geometry::Pose T = geometry::Pose::Identity();
    for (int k = from + 1; k <= to; ++k) T = m[k] * T;
    return T;
  };
  const geometry::Pose T0 = relative(motions);
  Matrix6d covariance = Matrix6d::Zero();
  const double h = 1e-6;
  for (int k = from + 1; k <= to; ++k) {
    Eigen::Matrix<double, 6, 6> J;
    for (int axis = 0; axis < 6; ++axis) {
      auto m = motions;
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d(axis) = h;
      m[k] = m[k] * exp_small(d);
      J.col(axis) = twist(T0.inverse() * relative(m)) / h;
    }
    Matrix6d pair_covariance;
    if (information[k].isZero(0)) {
      pair_covariance = Matrix6d::Zero();
      pair_covariance.diagonal() << Eigen::Vector3d::Constant(0.01),
          Eigen::Vector3d::Constant(std::pow(10 * M_PI / 180, 2));
    } else {
      pair_covariance = information[k].inverse();
    }
    covariance += J * pair_covariance * J.transpose();
  }
  const Matrix6d expected = covariance.inverse();
  const Matrix6d got = pose::chained_information(chained, information, from, to);
  EXPECT_LT((got - expected).norm() / expected.norm(), 1e-4) << got << "\n\n" << expected;
}

TEST(KeyframeGraph, FramesFollowTheirNearestKeyframe) {
  std::vector<geometry::Pose> chained;
  for (int i = 0; i < 7; ++i) chained.push_back(make_pose({0.1 * i, 0, 0}, 0.02 * i, {0, 1, 0}));
  const geometry::Pose shift = make_pose({0, 0.5, 0}, 0.1, {0, 0, 1});
  // Keyframes 1 and 5; the second moved by `shift`.
  const auto moved = pose::apply_keyframe_poses(chained, {1, 5}, {chained[1], shift * chained[5]});
  for (int i = 0; i < 7; ++i) {
    const geometry::Pose expected = i <= 3 ? chained[i] : shift * chained[i];  // 3: the tie
    EXPECT_TRUE(moved[i].isApprox(expected, 1e-12)) << i;
  }
}

// A synthetic room walked there and back (frames 0..29, then back to 0): the chained
// odometry given drift (1 mm and 0.1 degree per frame), the keyframes aligned for real.
// The graph's consecutive and loop edges bring the keyframes back to the true poses.
TEST(KeyframeGraph, RecoversTheTrueKeyframePosesOfADriftingLoop) {
  const auto& world = synthetic_world("pose_graph_test", world_options(1, 30, 160, 120, 31));
  const auto dataset = data::read_tum_dataset((world / "scene_000").string());
  std::vector<int> order;
  for (int i = 0; i < 30; ++i) order.push_back(i);
  for (int i = 28; i >= 0; --i) order.push_back(i);
  std::vector<geometry::Pose> truth, chained;
  const geometry::Pose drift = make_pose({0.001, 0.0005, 0}, 0.1 * M_PI / 180, {0.3, 1, 0.1});
  for (size_t i = 0; i < order.size(); ++i) {
    truth.push_back(*dataset.frames[order[i]].T_world_cam);
    chained.push_back(i == 0 ? truth[0]
                             : chained.back() * (truth[i - 1].inverse() * truth[i]) * drift);
  }
  const std::vector<Matrix6d> information(order.size(), Matrix6d::Identity() * 1e6);
  std::vector<int> keys;
  for (int i = 3; i < int(order.size()); i += 6) keys.push_back(i);
  std::vector<double> times;  // the walk's own clock (the way back repeats frames)
  for (size_t i = 0; i < order.size(); ++i) times.push_back(0.1 * double(i));
  auto frame = [&](int i) {
    pose::RgbdFrame f = pose::read_tum_frame(dataset, size_t(order[i]));
    f.time = times[i];
    return f;
  };
  // The default joins consecutive keyframes by the (drifting) chain; aligning them
  // directly is the option.
  for (const bool align_consecutive : {false, true}) {
    pose::GraphOptions options;
    options.loop_min_seconds = 1.0;  // 10 frames of this walk's clock
    options.align_consecutive = align_consecutive;
    const auto graph = pose::build_keyframe_graph(frame, keys, times, chained, information, options,
                                                  pose::OdometryOptions{});
    int aligned = 0, chain = 0, loops = 0;
    for (const auto& e : graph.edges) {
      aligned += e.source == pose::EdgeSource::kAligned;
      chain += e.source == pose::EdgeSource::kChained;
      loops += e.source == pose::EdgeSource::kLoop;
    }
    EXPECT_EQ(align_consecutive ? aligned : chain, int(keys.size()) - 1);
    EXPECT_GT(loops, 0);
    double drift_t = 0, worst_t = 0, worst_r = 0;
    for (size_t k = 0; k < keys.size(); ++k) {
      // Gauge-free: each keyframe relative to the first.
      const geometry::Pose true_rel = truth[keys[0]].inverse() * truth[keys[k]];
      drift_t = std::max(drift_t,
                         error_between(chained[keys[0]].inverse() * chained[keys[k]], true_rel).t);
      const auto e = error_between(
          graph.result.T_world_key[0].inverse() * graph.result.T_world_key[k], true_rel);
      worst_t = std::max(worst_t, e.t), worst_r = std::max(worst_r, e.r_deg);
    }
    std::printf(
        "%d aligned + %d chained + %d loop edges; chained drift up to %.1f mm, graph "
        "worst %.2f mm / %.3f deg\n",
        aligned, chain, loops, 1e3 * drift_t, 1e3 * worst_t, worst_r);
    EXPECT_GT(drift_t, 0.03);
    EXPECT_LT(worst_t, 0.005);
    EXPECT_LT(worst_r, 0.2);
  }
}

}  // namespace
}  // namespace mvcnet::test
