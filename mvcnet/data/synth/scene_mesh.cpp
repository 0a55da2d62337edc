#include "mvcnet/data/synth/scene_mesh.h"

#include <Eigen/Geometry>

namespace mvcnet::data::synth {
namespace {

// A quad c + a u + b v for a, b in {-1, 1}, its normal u x v.
void add_quad(io::LabelledMesh& m, const Eigen::Vector3d& c, const Eigen::Vector3d& u,
              const Eigen::Vector3d& v, Label label) {
  const int first = int(m.positions.size());
  const Eigen::Vector3f n = u.cross(v).normalized().cast<float>();
  for (const auto& [a, b] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
    m.positions.push_back((c + a * u + b * v).cast<float>());
    m.normals.push_back(n);
    m.labels.push_back(label);
  }
  m.triangles.emplace_back(first, first + 1, first + 2);
  m.triangles.emplace_back(first, first + 2, first + 3);
}

}  // namespace

io::LabelledMesh scene_mesh(const Scene& s) {
  io::LabelledMesh m;
  const Eigen::Vector3d R = s.room_size, h = R / 2;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  // The shell, normals into the room.
  add_quad(m, {h.x(), h.y(), 0}, h.x() * X, h.y() * Y, kFloor);
  add_quad(m, {h.x(), h.y(), R.z()}, h.y() * Y, h.x() * X, kCeiling);
  add_quad(m, {0, h.y(), h.z()}, h.y() * Y, h.z() * Z, kWall);
  add_quad(m, {R.x(), h.y(), h.z()}, h.z() * Z, h.y() * Y, kWall);
  add_quad(m, {h.x(), 0, h.z()}, h.z() * Z, h.x() * X, kWall);
  add_quad(m, {h.x(), R.y(), h.z()}, h.x() * X, h.z() * Z, kWall);
  for (const auto& b : s.boxes) {
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(b.yaw, Z).toRotationMatrix();
    const Eigen::Vector3d ex = rot * X * b.half.x(), ey = rot * Y * b.half.y(), ez = Z * b.half.z();
    add_quad(m, b.centre + ex, ey, ez, b.label);
    add_quad(m, b.centre - ex, ez, ey, b.label);
    add_quad(m, b.centre + ey, ez, ex, b.label);
    add_quad(m, b.centre - ey, ex, ez, b.label);
    add_quad(m, b.centre + ez, ex, ey, b.label);
    add_quad(m, b.centre - ez, ey, ex, b.label);
  }
  return m;
}

}  // namespace mvcnet::data::synth
