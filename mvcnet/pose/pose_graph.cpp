#include "mvcnet/pose/pose_graph.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

namespace mvcnet::pose {
namespace {

// An information matrix may be singular (a plane seen head-on leaves a direction
// unconstrained), but not indefinite beyond rounding: eigenvalues below -this x the
// largest one are refused. This project's choice.
constexpr double kInformationNegativeTolerance = 1e-9;
// Ceres' stopping rules (relative cost change, max-norm of the gradient, relative step).
// This project's choice: tight, since a keyframe graph is cheap to solve.
constexpr double kFunctionTolerance = 1e-14, kGradientTolerance = 1e-16,
                 kParameterTolerance = 1e-14;

// r = L^T d with information = L L^T (so that r^T r = d^T information d); d is the twist
// of E = T_cur_ref^-1 T_world_cur^-1 T_world_ref to first order: (t_E, 2 vec(q_E)), as
// Ceres' pose_graph_3d example weighs its edges.
struct EdgeResidual {
  Eigen::Quaterniond q_measured_inverse;
  Eigen::Vector3d t_measured;
  Matrix6d sqrt_information;  // L^T

  template <typename T>
  bool operator()(const T* q_ref, const T* t_ref, const T* q_cur, const T* t_cur,
                  T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> Q_ref(q_ref), Q_cur(q_cur);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_ref(t_ref), p_cur(t_cur);
    // T_world_cur^-1 T_world_ref.
    const Eigen::Quaternion<T> q_cur_ref = Q_cur.conjugate() * Q_ref;
    const Eigen::Matrix<T, 3, 1> t_cur_ref = Q_cur.conjugate() * (p_ref - p_cur);
    // The measured pose's inverse applied to it.
    const Eigen::Quaternion<T> q_error = q_measured_inverse.template cast<T>() * q_cur_ref;
    const Eigen::Matrix<T, 3, 1> t_error =
        q_measured_inverse.template cast<T>() * (t_cur_ref - t_measured.template cast<T>());
    const T sign = q_error.w() < T(0) ? T(-1) : T(1);  // q and -q are one rotation
    Eigen::Matrix<T, 6, 1> d;
    d << t_error, T(2) * sign * q_error.vec();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> weighted(residual);
    weighted = sqrt_information.template cast<T>() * d;
    return true;
  }
};

Matrix6d sqrt_information_of(const Matrix6d& information) {
  // L^T from an eigendecomposition (LLT would refuse a singular, semi-definite matrix).
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(information);
  const Eigen::Matrix<double, 6, 1> roots = eigen.eigenvalues().cwiseMax(0).cwiseSqrt();
  return roots.asDiagonal() * eigen.eigenvectors().transpose();
}

void check_edge(const PoseGraphEdge& edge, size_t index, size_t poses) {
  const std::string name = "pose graph edge " + std::to_string(index) + " (" +
                           std::to_string(edge.reference) + " -> " + std::to_string(edge.current) +
                           ")";
  if (edge.reference < 0 || edge.current < 0 || size_t(edge.reference) >= poses ||
      size_t(edge.current) >= poses || edge.reference == edge.current)
    throw std::invalid_argument(name + ": keyframe indices must be distinct and below " +
                                std::to_string(poses));
  const std::string problem = geometry::rigid_transform_problem(edge.T_cur_ref.matrix());
  if (!problem.empty())
    throw std::invalid_argument(name + ": T_cur_ref is not a rigid transform: " + problem);
  if (!edge.information.allFinite() ||
      !edge.information.isApprox(edge.information.transpose(), 1e-9))
    throw std::invalid_argument(name + ": the information matrix must be finite and symmetric");
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(edge.information);
  const double largest = eigen.eigenvalues().maxCoeff();
  if (eigen.eigenvalues().minCoeff() < -kInformationNegativeTolerance * std::max(largest, 1.0))
    throw std::invalid_argument(name + ": the information matrix is not positive semi-definite");
}

}  // namespace

const char* to_string(PoseGraphTermination termination) {
  switch (termination) {
    case PoseGraphTermination::kConverged:
      return "converged";
    case PoseGraphTermination::kMaxIterations:
      return "iteration limit reached";
    case PoseGraphTermination::kFailed:
      return "failed";
    case PoseGraphTermination::kNothingToSolve:
      return "nothing to solve";
  }
  return "unknown termination";
}

Eigen::Matrix<double, 6, 1> edge_error(const PoseGraphEdge& edge, const geometry::Pose& T_world_ref,
                                       const geometry::Pose& T_world_cur) {
  EdgeResidual residual{Eigen::Quaterniond(edge.T_cur_ref.rotation()).conjugate(),
                        edge.T_cur_ref.translation(), Matrix6d::Identity()};
  const Eigen::Quaterniond q_ref(T_world_ref.rotation()), q_cur(T_world_cur.rotation());
  const Eigen::Vector3d t_ref = T_world_ref.translation(), t_cur = T_world_cur.translation();
  Eigen::Matrix<double, 6, 1> d;
  residual(q_ref.coeffs().data(), t_ref.data(), q_cur.coeffs().data(), t_cur.data(), d.data());
  return d;
}

PoseGraphResult optimize_pose_graph(const std::vector<geometry::Pose>& T_world_key,
                                    const std::vector<PoseGraphEdge>& edges,
                                    const PoseGraphOptions& options) {
  for (size_t i = 0; i < T_world_key.size(); ++i) {
    const std::string problem = geometry::rigid_transform_problem(T_world_key[i].matrix());
    if (!problem.empty())
      throw std::invalid_argument("pose graph: initial pose " + std::to_string(i) +
                                  " is not a rigid transform: " + problem);
  }
  for (size_t e = 0; e < edges.size(); ++e) check_edge(edges[e], e, T_world_key.size());
  if (options.max_iterations < 1)
    throw std::invalid_argument("pose graph: max_iterations must be at least 1");

  PoseGraphResult result;
  result.T_world_key = T_world_key;
  auto costs_at = [&](const std::vector<geometry::Pose>& poses) {
    std::vector<double> costs;
    for (const auto& edge : edges) {
      const auto d = edge_error(edge, poses[edge.reference], poses[edge.current]);
      costs.push_back(d.dot(edge.information * d));
    }
    return costs;
  };
  result.edge_costs = costs_at(T_world_key);
  for (double c : result.edge_costs) result.initial_cost += c;
  result.final_cost = result.initial_cost;
  if (T_world_key.size() < 2 || edges.empty()) return result;

  // Parameters: a unit quaternion (x, y, z, w, Eigen's order) and a translation per keyframe.
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> translations;
  for (const auto& T : T_world_key) {
    rotations.emplace_back(T.rotation());
    rotations.back().normalize();
    translations.push_back(T.translation());
  }
  ceres::Problem problem;  // owns the cost functions and the manifold
  ceres::Manifold* quaternion_manifold = new ceres::EigenQuaternionManifold;
  for (const auto& edge : edges) {
    auto* cost = new ceres::AutoDiffCostFunction<EdgeResidual, 6, 4, 3, 4, 3>(
        new EdgeResidual{Eigen::Quaterniond(edge.T_cur_ref.rotation()).normalized().conjugate(),
                         edge.T_cur_ref.translation(), sqrt_information_of(edge.information)});
    problem.AddResidualBlock(cost, nullptr, rotations[edge.reference].coeffs().data(),
                             translations[edge.reference].data(),
                             rotations[edge.current].coeffs().data(),
                             translations[edge.current].data());
  }
  bool manifold_owned = false;
  for (size_t k = 0; k < rotations.size(); ++k) {
    double* q = rotations[k].coeffs().data();
    if (!problem.HasParameterBlock(q)) continue;  // a keyframe no edge reaches
    problem.SetManifold(q, quaternion_manifold);
    manifold_owned = true;
  }
  if (!manifold_owned) delete quaternion_manifold;
  // The gauge: the first keyframe stays where it is.
  if (problem.HasParameterBlock(rotations[0].coeffs().data())) {
    problem.SetParameterBlockConstant(rotations[0].coeffs().data());
    problem.SetParameterBlockConstant(translations[0].data());
  }

  ceres::Solver::Options solver_options;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.num_threads = 1;  // the graphs here are small
  solver_options.logging_type = ceres::SILENT;
  // Tighter than Ceres' defaults (1e-6, 1e-10, 1e-8): the graphs are small, and the
  // defaults stop a few micrometres short of the optimum.
  solver_options.function_tolerance = kFunctionTolerance;
  solver_options.gradient_tolerance = kGradientTolerance;
  solver_options.parameter_tolerance = kParameterTolerance;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  result.report = summary.BriefReport();
  // The first entry is the start.
  result.iterations = std::max(0, int(summary.iterations.size()) - 1);
  if (summary.termination_type == ceres::CONVERGENCE)
    result.termination = PoseGraphTermination::kConverged;
  else if (summary.termination_type == ceres::NO_CONVERGENCE)
    result.termination = PoseGraphTermination::kMaxIterations;
  else {
    result.termination = PoseGraphTermination::kFailed;
    return result;
  }
  for (size_t k = 0; k < rotations.size(); ++k) {
    geometry::Pose T = geometry::Pose::Identity();
    T.linear() = rotations[k].normalized().toRotationMatrix();
    T.translation() = translations[k];
    result.T_world_key[k] = T;
  }
  result.edge_costs = costs_at(result.T_world_key);
  result.final_cost = 0;
  for (double c : result.edge_costs) result.final_cost += c;
  return result;
}

}  // namespace mvcnet::pose
