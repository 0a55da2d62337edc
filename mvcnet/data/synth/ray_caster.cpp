#include "mvcnet/data/synth/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mvcnet::data::synth {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool slab(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& o,
          const Eigen::Vector3d& inv, double t_max, double& t_enter) {
  double t0 = 0, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    double n = (lo[a] - o[a]) * inv[a], f = (hi[a] - o[a]) * inv[a];
    if (n > f) std::swap(n, f);
    t0 = std::max(t0, n);
    t1 = std::min(t1, f);
    if (t0 > t1) return false;
  }
  t_enter = t0;
  return true;
}

}  // namespace

RayCaster::RayCaster(const Scene& scene) : scene_(scene) {
  const int n = static_cast<int>(scene.boxes.size());
  for (const auto& b : scene.boxes) {
    const double c = std::abs(std::cos(b.yaw)), s = std::abs(std::sin(b.yaw));
    const Eigen::Vector3d ext(c * b.half.x() + s * b.half.y(), s * b.half.x() + c * b.half.y(),
                              b.half.z());
    cos_.push_back(std::cos(b.yaw));
    sin_.push_back(std::sin(b.yaw));
    lo_.push_back(b.centre - ext);
    hi_.push_back(b.centre + ext);
  }
  order_.resize(n);
  for (int i = 0; i < n; ++i) order_[i] = i;
  if (n > 0) build(0, n);
}

int RayCaster::build(int first, int count) {
  Node node;
  node.lo = Eigen::Vector3d::Constant(kInf);
  node.hi = Eigen::Vector3d::Constant(-kInf);
  for (int i = first; i < first + count; ++i) {
    node.lo = node.lo.cwiseMin(lo_[order_[i]]);
    node.hi = node.hi.cwiseMax(hi_[order_[i]]);
  }
  const int index = static_cast<int>(nodes_.size());
  nodes_.push_back(node);
  if (count <= 4) {
    nodes_[index].first = first;
    nodes_[index].count = count;
    return index;
  }
  // Median split along the longest axis of the box centres.
  int axis = 0;
  (node.hi - node.lo).maxCoeff(&axis);
  const int mid = first + count / 2;
  std::nth_element(
      order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
      [&](int a, int b) { return lo_[a][axis] + hi_[a][axis] < lo_[b][axis] + hi_[b][axis]; });
  const int left = build(first, mid - first);
  const int right = build(mid, first + count - mid);
  nodes_[index].left = left;
  nodes_[index].right = right;
  return index;
}

bool RayCaster::hit_box(int index, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max,
                        Hit& hit) const {
  const Box& b = scene_.boxes[index];
  // Into the box frame: rotate by -yaw about z.
  const double c = cos_[index], s = sin_[index];
  const Eigen::Vector3d p = o - b.centre;
  const Eigen::Vector3d lo(c * p.x() + s * p.y(), -s * p.x() + c * p.y(), p.z());
  const Eigen::Vector3d ld(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  double t0 = 1e-9, t1 = t_max;
  int axis = -1;
  double sign = 0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(ld[a]) < 1e-15) {
      if (std::abs(lo[a]) > b.half[a]) return false;
      continue;
    }
    double n = (-b.half[a] - lo[a]) / ld[a], f = (b.half[a] - lo[a]) / ld[a];
    double sn = -1;
    if (n > f) std::swap(n, f), sn = 1;
    if (n > t0) t0 = n, axis = a, sign = sn;
    t1 = std::min(t1, f);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // the origin is inside the box
  hit.t = t0;
  Eigen::Vector3d ln = Eigen::Vector3d::Zero();
  ln[axis] = sign;
  hit.normal = Eigen::Vector3d(c * ln.x() - s * ln.y(), s * ln.x() + c * ln.y(), ln.z());
  const Eigen::Vector3d q = lo + t0 * ld;
  // Texture coordinates on the face: the two in-plane axes.
  hit.local = axis == 0   ? Eigen::Vector3d(q.y(), q.z(), 0)
              : axis == 1 ? Eigen::Vector3d(q.x(), q.z(), 0)
                          : Eigen::Vector3d(q.x(), q.y(), 0);
  hit.material = &b.material;
  hit.label = b.label;
  hit.instance = b.instance;
  return true;
}

void RayCaster::hit_room(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit) const {
  const Eigen::Vector3d& size = scene_.room_size;
  double best = kInf;
  int face = -1;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) continue;
    const double t = ((d[a] > 0 ? size[a] : 0.0) - o[a]) / d[a];
    if (t > 0 && t < best) best = t, face = a * 2 + (d[a] > 0);
  }
  hit.t = best;
  const Eigen::Vector3d p = o + best * d;
  hit.normal = Eigen::Vector3d::Zero();
  switch (face) {
    case 0:
    case 1:  // x walls
      hit.normal.x() = face == 0 ? 1 : -1;
      hit.local = {p.y(), p.z(), 0};
      hit.material = &scene_.walls[face];
      hit.label = kWall;
      break;
    case 2:
    case 3:  // y walls
      hit.normal.y() = face == 2 ? 1 : -1;
      hit.local = {p.x(), p.z(), 0};
      hit.material = &scene_.walls[face];
      hit.label = kWall;
      break;
    case 4:  // floor
      hit.normal.z() = 1;
      hit.local = {p.x(), p.y(), 0};
      hit.material = &scene_.floor;
      hit.label = kFloor;
      break;
    default:  // ceiling
      hit.normal.z() = -1;
      hit.local = {p.x(), p.y(), 0};
      hit.material = &scene_.ceiling;
      hit.label = kCeiling;
      break;
  }
  hit.instance = 0;
}

Hit RayCaster::cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
  Hit best;
  hit_room(o, d, best);
  if (nodes_.empty()) {
    best.point = o + best.t * d;
    return best;
  }
  const Eigen::Vector3d inv(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z());
  int stack[64];
  int top = 0;
  stack[top++] = 0;
  Hit candidate;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    double t_enter;
    if (!slab(n.lo, n.hi, o, inv, best.t, t_enter)) continue;
    if (n.left < 0) {
      for (int i = n.first; i < n.first + n.count; ++i)
        if (hit_box(order_[i], o, d, best.t, candidate) && candidate.t < best.t) best = candidate;
    } else {
      stack[top++] = n.left;
      stack[top++] = n.right;
    }
  }
  best.point = o + best.t * d;
  return best;
}

}  // namespace mvcnet::data::synth
