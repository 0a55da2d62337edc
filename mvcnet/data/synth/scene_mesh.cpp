#include "mvcnet/data/synth/scene_mesh.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <unordered_map>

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

// The key of a dense vertex: its position's, normal's and label's bits (-0 made +0).
struct DenseVertexKey {
  uint32_t bits[7];
  bool operator==(const DenseVertexKey& o) const {
    return std::memcmp(bits, o.bits, sizeof bits) == 0;
  }
};
struct DenseVertexHash {
  size_t operator()(const DenseVertexKey& k) const {
    uint64_t h = 1469598103934665603ULL;  // FNV-1a over the words
    for (const uint32_t w : k.bits) h = (h ^ w) * 1099511628211ULL;
    return size_t(h);
  }
};
DenseVertexKey dense_key(const Eigen::Vector3f& p, const Eigen::Vector3f& n, int32_t label) {
  DenseVertexKey k;
  for (int i = 0; i < 3; ++i) {
    const float a = p[i] + 0.0f, b = n[i] + 0.0f;
    std::memcpy(&k.bits[i], &a, 4);
    std::memcpy(&k.bits[3 + i], &b, 4);
  }
  std::memcpy(&k.bits[6], &label, 4);
  return k;
}

}  // namespace

io::LabelledMesh subdivide_mesh(const io::LabelledMesh& mesh, double spacing) {
  if (!(spacing > 0))
    throw std::invalid_argument("subdivide_mesh: spacing must be above 0, got " +
                                std::to_string(spacing));
  if (mesh.labels.size() != mesh.positions.size())
    throw std::invalid_argument("subdivide_mesh: one label per vertex needed");
  const bool normals = mesh.normals.size() == mesh.positions.size();
  io::LabelledMesh out;
  std::unordered_map<DenseVertexKey, int, DenseVertexHash> index;
  std::vector<int> grid;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.positions[size_t(t[0])].cast<double>(),
                          b = mesh.positions[size_t(t[1])].cast<double>(),
                          c = mesh.positions[size_t(t[2])].cast<double>();
    const int32_t label = mesh.labels[size_t(t[0])];
    const Eigen::Vector3f normal = normals ? mesh.normals[size_t(t[0])] : Eigen::Vector3f::Zero();
    const double longest = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
    const double steps = std::max(1.0, std::ceil(longest / spacing));
    if (!(steps <= 1e4))
      throw std::invalid_argument("subdivide_mesh: a triangle " + std::to_string(longest) +
                                  " m long would need more than 1e4 steps of " +
                                  std::to_string(spacing) + " m");
    const int n = int(steps);
    // grid[i * (n + 1) + j]: the vertex a + (b - a) i / n + (c - a) j / n.
    grid.assign(size_t(n + 1) * size_t(n + 1), -1);
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const Eigen::Vector3f p =
            (a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n)).cast<float>();
        const auto [it, fresh] =
            index.emplace(dense_key(p, normal, label), int(out.positions.size()));
        if (fresh) {
          out.positions.push_back(p);
          if (normals) out.normals.push_back(normal);
          out.labels.push_back(label);
        }
        grid[size_t(i) * size_t(n + 1) + size_t(j)] = it->second;
      }
    auto at = [&](int i, int j) { return grid[size_t(i) * size_t(n + 1) + size_t(j)]; };
    // The winding of (a, b, c) is kept: (i, j), (i + 1, j), (i, j + 1) and
    // (i + 1, j), (i + 1, j + 1), (i, j + 1) turn as (a, b, c) does.
    for (int i = 0; i < n; ++i)
      for (int j = 0; i + j < n; ++j) {
        out.triangles.emplace_back(at(i, j), at(i + 1, j), at(i, j + 1));
        if (i + j + 1 < n) out.triangles.emplace_back(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
      }
  }
  return out;
}

void mark_scanned(const io::LabelledMesh& mesh, const cv::Mat& depth_true,
                  const geometry::Pose& T_world_cam, const geometry::Pinhole& cam, double max_range,
                  std::vector<uint8_t>& seen) {
  if (seen.size() != mesh.positions.size())
    throw std::invalid_argument("mark_scanned: one entry per vertex needed");
  if (depth_true.type() != CV_32F || depth_true.cols != cam.width || depth_true.rows != cam.height)
    throw std::invalid_argument(
        "mark_scanned: the depth must be float metres of the camera's size");
  const Eigen::Matrix3d R = T_world_cam.linear().transpose();
  const Eigen::Vector3d t = -(R * T_world_cam.translation());
  const int64_t n = int64_t(mesh.positions.size());
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    if (seen[size_t(i)]) continue;
    const Eigen::Vector3d q = R * mesh.positions[size_t(i)].cast<double>() + t;
    if (q.z() <= 0) continue;
    const long u = std::lround(cam.fx * q.x() / q.z() + cam.cx);
    const long v = std::lround(cam.fy * q.y() / q.z() + cam.cy);
    if (u < 0 || v < 0 || u >= depth_true.cols || v >= depth_true.rows) continue;
    const float d = depth_true.at<float>(int(v), int(u));
    if (d > 0 && d <= max_range && std::abs(d - q.z()) <= kScannedTolerance) seen[size_t(i)] = 1;
  }
}

io::LabelledMesh scanned_part(const io::LabelledMesh& m, const std::vector<uint8_t>& scanned) {
  if (scanned.size() != m.positions.size())
    throw std::invalid_argument("scanned_part: one entry per vertex needed");
  std::vector<uint8_t> used(m.positions.size(), 0);
  for (const auto& t : m.triangles)
    if (scanned[size_t(t[0])] && scanned[size_t(t[1])] && scanned[size_t(t[2])])
      used[size_t(t[0])] = used[size_t(t[1])] = used[size_t(t[2])] = 1;
  io::LabelledMesh out;
  std::vector<int> index(m.positions.size(), -1);
  const bool normals = m.normals.size() == m.positions.size();
  for (size_t i = 0; i < m.positions.size(); ++i)
    if (used[i]) {
      index[i] = int(out.positions.size());
      out.positions.push_back(m.positions[i]);
      if (normals) out.normals.push_back(m.normals[i]);
      out.labels.push_back(m.labels[i]);
    }
  for (const auto& t : m.triangles)
    if (scanned[size_t(t[0])] && scanned[size_t(t[1])] && scanned[size_t(t[2])])
      out.triangles.emplace_back(index[size_t(t[0])], index[size_t(t[1])], index[size_t(t[2])]);
  return out;
}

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
