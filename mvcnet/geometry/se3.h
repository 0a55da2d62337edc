// Rigid transforms with Eigen. T_a_b maps points from frame b into frame a.
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <string>

namespace mvcnet::geometry {

using Pose = Eigen::Isometry3d;

// TUM convention: translation and unit quaternion (x y z w).
inline Pose pose_from_tum(const std::array<double, 7>& txyz_qxyzw) {
  const auto& v = txyz_qxyzw;
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  Pose T = Pose::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}

inline std::array<double, 7> pose_to_tum(const Pose& T) {
  Eigen::Quaterniond q(T.rotation());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;  // one canonical sign
  const auto& t = T.translation();
  return {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
}

// The fraction a of the motion T along a constant velocity, to first order in the
// translation's coupling with the rotation (for the milliseconds between a Kinect's
// colour and depth images).
inline Pose fraction_of(const Pose& T, double a) {
  const Eigen::AngleAxisd rotation(T.rotation());
  Pose F = Pose::Identity();
  F.linear() = Eigen::AngleAxisd(a * rotation.angle(), rotation.axis()).toRotationMatrix();
  F.translation() = a * T.translation();
  return F;
}

// Inverse of a rigid transform: [R^T, -R^T t].
inline Eigen::Matrix4d rigid_inverse(const Eigen::Matrix4d& m) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d Rt = m.topLeftCorner<3, 3>().transpose();
  inv.topLeftCorner<3, 3>() = Rt;
  inv.topRightCorner<3, 1>() = -Rt * m.topRightCorner<3, 1>();
  return inv;
}

// Empty string when m is a finite rigid transform (orthonormal rotation with det +1
// within tol, last row 0 0 0 1); otherwise what is wrong with it.
inline std::string rigid_transform_problem(const Eigen::Matrix4d& m, double tol = 1e-4) {
  if (!m.allFinite()) return "has non-finite entries";
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    return "last row is not [0 0 0 1]";
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > tol)
    return "rotation is not orthonormal";
  if (R.determinant() < 0) return "rotation is a reflection (determinant -1)";
  return "";
}

}  // namespace mvcnet::geometry
