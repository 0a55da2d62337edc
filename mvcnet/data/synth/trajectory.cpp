#include "mvcnet/data/synth/trajectory.h"

#include <algorithm>
#include <cmath>

#include "mvcnet/data/synth/random.h"

namespace mvcnet::data::synth {

std::vector<geometry::Pose> make_trajectory(const Scene& scene, int frames, double fps,
                                            uint64_t seed) {
  Rng rng(mix64(seed) ^ 0xbb67ae8584caa73bULL);
  const Eigen::Vector3d size = scene.room_size;
  const Eigen::Vector3d centre(size.x() / 2, size.y() / 2, rng.uniform(1.35, 1.55));
  const Eigen::Vector3d reach(std::max(0.05, size.x() / 2 - 0.75),
                              std::max(0.05, size.y() / 2 - 0.75), 0.15);
  struct Wave {
    Eigen::Vector3d amplitude;
    double omega, phase;
  };
  std::vector<Wave> waves;
  for (int k = 0; k < 3; ++k) {
    // One draw per statement (a call's arguments have no order; GCC's right to left kept).
    const double az = rng.uniform(0.2, 0.33), ay = rng.uniform(0.15, 0.33);
    const Eigen::Vector3d a(rng.uniform(0.15, 0.33), ay, az);
    waves.push_back({a.cwiseProduct(reach), rng.uniform(0.12, 0.35), rng.uniform(0, 6.283)});
  }
  // The sequence of things looked at, 3-6 s each, the view turning smoothly between them.
  const auto& poi = scene.points_of_interest;
  std::vector<Eigen::Vector3d> targets;
  std::vector<double> starts;
  double t_total = frames / fps, t = 0;
  while (t <= t_total + 4) {
    const double dz = rng.uniform(-0.2, 0.2), dy = rng.uniform(-0.3, 0.3);
    const double dx = rng.uniform(-0.3, 0.3);
    targets.push_back(poi[rng.integer(0, int(poi.size()) - 1)] + Eigen::Vector3d(dx, dy, dz));
    starts.push_back(t);
    t += rng.uniform(3.0, 6.0);
  }
  const double shake_f1 = rng.uniform(0.8, 1.6), shake_f2 = rng.uniform(1.7, 2.6);
  const double shake_p1 = rng.uniform(0, 6.283), shake_p2 = rng.uniform(0, 6.283);

  std::vector<geometry::Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double ti = i / fps;
    Eigen::Vector3d p = centre;
    for (const auto& w : waves) p += w.amplitude * std::sin(w.omega * ti + w.phase);
    size_t k = 0;
    while (k + 1 < starts.size() && starts[k + 1] <= ti) ++k;
    const double span = (k + 1 < starts.size() ? starts[k + 1] : starts[k] + 3) - starts[k];
    const double s = std::clamp((ti - starts[k]) / span, 0.0, 1.0);
    const double blend = 0.5 - 0.5 * std::cos(3.14159265358979 * s);
    const Eigen::Vector3d next = targets[std::min(k + 1, targets.size() - 1)];
    Eigen::Vector3d target = targets[k] * (1 - blend) + next * blend;
    // Hand shake: small angular wobble, applied as a shift of the target.
    const double dist = (target - p).norm();
    target += dist * Eigen::Vector3d(0.02 * std::sin(6.283 * shake_f1 * ti + shake_p1),
                                     0.02 * std::cos(6.283 * shake_f2 * ti + shake_p2),
                                     0.015 * std::sin(6.283 * shake_f2 * ti + shake_p1));
    Eigen::Vector3d forward = (target - p).normalized();
    if (std::abs(forward.z()) > 0.95)
      forward =
          Eigen::Vector3d(forward.x(), forward.y(), 0.95 * (forward.z() > 0 ? 1 : -1)).normalized();
    const Eigen::Vector3d up(0, 0, 1);
    const Eigen::Vector3d right = forward.cross(up).normalized();
    const Eigen::Vector3d down = forward.cross(right);
    geometry::Pose T = geometry::Pose::Identity();
    T.linear().col(0) = right;
    T.linear().col(1) = down;
    T.linear().col(2) = forward;
    T.translation() = p;
    poses.push_back(T);
  }
  return poses;
}

}  // namespace mvcnet::data::synth
