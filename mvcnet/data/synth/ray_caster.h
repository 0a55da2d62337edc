// Exact ray casting against a scene's boxes (a bounding-volume hierarchy over their
// world-space bounds) and the room's inner faces.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "mvcnet/data/synth/scene.h"

namespace mvcnet::data::synth {

struct Hit {
  double t = 0;            // ray parameter: the depth when the direction has camera z = 1
  Eigen::Vector3d point;   // world
  Eigen::Vector3d normal;  // world, facing the ray
  Eigen::Vector3d local;   // position in the surface's own frame (texture coordinates)
  const Material* material = nullptr;
  Label label = kVoid;
  uint32_t instance = 0;  // 0 for the room's faces
};

class RayCaster {
 public:
  explicit RayCaster(const Scene& scene);
  // The nearest surface along origin + t * direction, t > 0. The room encloses every
  // camera inside it, so every ray from inside hits something.
  Hit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int first = 0, count = 0;   // leaf: boxes order_[first, first + count)
  };
  int build(int first, int count);
  bool hit_box(int index, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max,
               Hit& hit) const;
  void hit_room(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit) const;

  const Scene& scene_;
  std::vector<Node> nodes_;
  std::vector<int> order_;
  std::vector<Eigen::Vector3d> lo_, hi_;  // world bounds per box
  std::vector<double> cos_, sin_;         // of each box's yaw
};

}  // namespace mvcnet::data::synth
