#include "mvcnet/data/synth/scene.h"

#include <algorithm>
#include <cmath>

#include "mvcnet/data/synth/random.h"

namespace mvcnet::data::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3f hsv(double h, double s, double v) {
  h = std::fmod(std::fmod(h, 1.0) + 1.0, 1.0) * 6.0;
  const int i = int(h);
  const double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  const double rgb[6][3] = {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}};
  return Eigen::Vector3f(float(rgb[i % 6][0]), float(rgb[i % 6][1]), float(rgb[i % 6][2]));
}

// Class-correlated but overlapping appearance: every class has a typical hue range and
// brightness, wide enough that colour alone does not tell the class.
struct Look {
  double hue, hue_spread, sat_lo, sat_hi, val_lo, val_hi;
};
Look look_of(Label l) {
  switch (l) {
    case kBed:
      return {0.60, 0.35, 0.1, 0.5, 0.5, 0.95};
    case kBooks:
      return {0.00, 0.50, 0.3, 0.9, 0.3, 0.9};
    case kChair:
      return {0.08, 0.30, 0.2, 0.7, 0.2, 0.7};
    case kFurniture:
      return {0.08, 0.20, 0.2, 0.6, 0.25, 0.75};
    case kObjects:
      return {0.50, 0.50, 0.2, 0.9, 0.3, 0.95};
    case kPicture:
      return {0.30, 0.50, 0.2, 0.8, 0.3, 0.9};
    case kSofa:
      return {0.95, 0.40, 0.2, 0.7, 0.25, 0.8};
    case kTable:
      return {0.07, 0.15, 0.3, 0.7, 0.25, 0.7};
    case kTv:
      return {0.60, 0.10, 0.0, 0.2, 0.03, 0.2};
    case kWall:
      return {0.10, 0.25, 0.0, 0.25, 0.6, 0.95};
    case kCeiling:
      return {0.10, 0.10, 0.0, 0.1, 0.8, 1.0};
    case kFloor:
      return {0.07, 0.10, 0.2, 0.6, 0.25, 0.7};
    case kWindow:
      return {0.57, 0.05, 0.05, 0.3, 0.85, 1.0};
    default:
      return {0.0, 0.5, 0.0, 0.5, 0.2, 0.8};
  }
}

Material material_for(Label l, Rng& rng) {
  const Look k = look_of(l);
  Material m;
  const double h = k.hue + rng.uniform(-k.hue_spread, k.hue_spread);
  const double s = rng.uniform(k.sat_lo, k.sat_hi), v = rng.uniform(k.val_lo, k.val_hi);
  m.albedo = hsv(h, s, v);
  // Draws are made one per statement throughout: a call's arguments are evaluated in an
  // unspecified order (GCC's right to left, clang's left to right), and a seed must give
  // the same world whatever compiled it. Their order is the one GCC built every world with.
  const double dv = rng.uniform(0.55, 0.9), ds = rng.uniform(0.6, 1.0);
  const double dh = rng.uniform(-0.08, 0.08);
  m.albedo2 = hsv(h + dh, s * ds, v * dv);
  const int p = rng.integer(0, 4);
  m.pattern = static_cast<Pattern>(p);
  m.scale = float(rng.uniform(0.03, 0.3));
  if (l == kFloor) m.pattern = rng.chance(0.5) ? Pattern::kGrain : Pattern::kChecker;
  if (l == kWindow) m.emissive = true;
  if (l == kTv) m.pattern = Pattern::kFlat;
  // Dark, matte surfaces (TV screens, some upholstery) absorb the sensor's infrared.
  m.absorbing = l == kTv || (v < 0.25 && rng.chance(0.5));
  return m;
}

class Builder {
 public:
  Builder(Scene& s, Rng& rng) : s_(s), rng_(rng) {}

  void box(Label l, Eigen::Vector3d centre, Eigen::Vector3d half, double yaw, const Material& m) {
    s_.boxes.push_back({centre, half, yaw, l, ++instance_, m});
  }
  // Parts of one piece of furniture share a material: it is one instance in colour.
  Material material(Label l) { return material_for(l, rng_); }
  uint32_t instances() const { return instance_; }

  // A point in the object's frame (x along its width, y along its depth) to world.
  static Eigen::Vector3d place(const Eigen::Vector3d& origin, double yaw, double x, double y,
                               double z) {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return origin + Eigen::Vector3d(c * x - s * y, s * x + c * y, z);
  }

 private:
  Scene& s_;
  Rng& rng_;
  uint32_t instance_ = 0;
};

// Footprint bookkeeping so that furniture does not overlap.
struct Footprint {
  double x0, y0, x1, y1;
  bool overlaps(const Footprint& o, double margin) const {
    return x0 - margin < o.x1 && o.x0 - margin < x1 && y0 - margin < o.y1 && o.y0 - margin < y1;
  }
};

}  // namespace

Scene generate_scene(uint64_t seed) {
  Rng rng(mix64(seed) ^ 0x6a09e667f3bcc909ULL);
  Scene s;
  s.room_size = {rng.uniform(4.0, 6.5), rng.uniform(3.5, 5.5), rng.uniform(2.4, 2.9)};
  const double X = s.room_size.x(), Y = s.room_size.y(), Z = s.room_size.z();
  s.floor = material_for(kFloor, rng);
  s.ceiling = material_for(kCeiling, rng);
  const Material wall = material_for(kWall, rng);
  for (int i = 0; i < 4; ++i) {
    s.walls.push_back(wall);
    if (rng.chance(0.3)) s.walls.back() = material_for(kWall, rng);  // an accent wall
  }
  Builder b(s, rng);

  // Windows and pictures: thin boxes on the walls.
  auto on_wall = [&](int wall_index, double along, double z, double w, double h, double thick) {
    Eigen::Vector3d c, half;
    switch (wall_index) {
      case 0:
        c = {thick, along, z}, half = {thick, w / 2, h / 2};
        break;
      case 1:
        c = {X - thick, along, z}, half = {thick, w / 2, h / 2};
        break;
      case 2:
        c = {along, thick, z}, half = {w / 2, thick, h / 2};
        break;
      default:
        c = {along, Y - thick, z}, half = {w / 2, thick, h / 2};
        break;
    }
    return std::make_pair(c, half);
  };
  const int windows = rng.integer(1, 3);
  for (int i = 0; i < windows; ++i) {
    const int w = rng.integer(0, 3);
    const double len = w < 2 ? Y : X;
    const double width = rng.uniform(0.8, 1.6);
    const double tall = rng.uniform(0.9, 1.3), at = rng.uniform(1.3, 1.7);
    const double along = rng.uniform(width / 2 + 0.3, len - width / 2 - 0.3);
    auto [c, h] = on_wall(w, along, at, width, tall, 0.01);
    b.box(kWindow, c, h, 0, b.material(kWindow));
    s.points_of_interest.push_back(
        c + Eigen::Vector3d(0, 0, 0.4));  // looking up at it shows the ceiling
  }
  const int pictures = rng.integer(1, 4);
  for (int i = 0; i < pictures; ++i) {
    const int w = rng.integer(0, 3);
    const double len = w < 2 ? Y : X;
    const double width = rng.uniform(0.3, 1.0);
    const double tall = width * rng.uniform(0.6, 1.2), at = rng.uniform(1.4, 1.9);
    const double along = rng.uniform(width / 2 + 0.2, len - width / 2 - 0.2);
    auto [c, h] = on_wall(w, along, at, width, tall, 0.02);
    b.box(kPicture, c, h, 0, b.material(kPicture));
    s.points_of_interest.push_back(c);
  }

  std::vector<Footprint> used;
  // Tries to put a w x d footprint with yaw 0 / 90 deg somewhere free; against a wall
  // when `against_wall`.
  auto find_spot = [&](double w, double d, bool against_wall, Eigen::Vector3d& origin,
                       double& yaw) {
    for (int attempt = 0; attempt < 60; ++attempt) {
      yaw = rng.integer(0, 3) * kPi / 2;
      const bool swap = std::fmod(yaw / (kPi / 2), 2.0) > 0.5;
      const double ex = (swap ? d : w) / 2, ey = (swap ? w : d) / 2;
      double cx = rng.uniform(ex + 0.05, X - ex - 0.05), cy = rng.uniform(ey + 0.05, Y - ey - 0.05);
      if (against_wall) {
        const int wall_index = rng.integer(0, 3);
        // The object's back (local -y) faces the wall.
        if (wall_index == 0) cx = ex + 0.02, yaw = -kPi / 2;
        if (wall_index == 1) cx = X - ex - 0.02, yaw = kPi / 2;
        if (wall_index == 2) cy = ey + 0.02, yaw = 0;
        if (wall_index == 3) cy = Y - ey - 0.02, yaw = kPi;
        const bool sw = wall_index < 2;
        const double ex2 = (sw ? d : w) / 2, ey2 = (sw ? w : d) / 2;
        if (wall_index < 2)
          cy = rng.uniform(ey2 + 0.05, Y - ey2 - 0.05),
          cx = wall_index == 0 ? ex2 + 0.02 : X - ex2 - 0.02;
        else
          cx = rng.uniform(ex2 + 0.05, X - ex2 - 0.05),
          cy = wall_index == 2 ? ey2 + 0.02 : Y - ey2 - 0.02;
        Footprint f{cx - ex2, cy - ey2, cx + ex2, cy + ey2};
        bool free = true;
        for (const auto& u : used) free = free && !f.overlaps(u, 0.15);
        if (!free) continue;
        used.push_back(f);
        origin = {cx, cy, 0};
        return true;
      }
      Footprint f{cx - ex, cy - ey, cx + ex, cy + ey};
      bool free = true;
      for (const auto& u : used) free = free && !f.overlaps(u, 0.3);
      if (!free) continue;
      used.push_back(f);
      origin = {cx, cy, 0};
      return true;
    }
    return false;
  };
  auto part = [&](Label l, const Material& m, const Eigen::Vector3d& o, double yaw, double x,
                  double y, double z, double hx, double hy, double hz) {
    b.box(l, Builder::place(o, yaw, x, y, z), {hx, hy, hz}, yaw, m);
  };
  auto small_items = [&](const Eigen::Vector3d& o, double yaw, double top, double w, double d,
                         int n) {
    for (int i = 0; i < n; ++i) {
      const bool book = rng.chance(0.5);
      const Label l = book ? kBooks : kObjects;
      const double hx = book ? rng.uniform(0.015, 0.03) : rng.uniform(0.03, 0.1);
      const double hy = book ? rng.uniform(0.08, 0.12) : rng.uniform(0.03, 0.1);
      const double hz = book ? rng.uniform(0.09, 0.14) : rng.uniform(0.03, 0.15);
      const double x = rng.uniform(-w / 2 + 0.1, w / 2 - 0.1),
                   y = rng.uniform(-d / 2 + 0.1, d / 2 - 0.1);
      if (book) {  // a row of books
        for (int k = 0; k < rng.integer(2, 6); ++k) {
          const double tall = hz * rng.uniform(0.8, 1.1);
          const Material look = b.material(kBooks);
          part(kBooks, look, o, yaw, x + k * 2.1 * hx, y, top + hz, hx, hy, tall);
        }
      } else {
        part(l, b.material(l), o, yaw, x, y, top + hz, hx, hy, hz);
      }
    }
  };

  Eigen::Vector3d o;
  double yaw;
  if (rng.chance(0.7) && find_spot(1.6, 2.1, true, o, yaw)) {  // bed
    const Material m = b.material(kBed);
    part(kBed, m, o, yaw, 0, 0, 0.25, 0.8, 1.0, 0.25);
    part(kBed, b.material(kBed), o, yaw, 0, 0.05, 0.55, 0.75, 0.92, 0.06);  // mattress/cover
    part(kBed, m, o, yaw, 0, -1.0, 0.55, 0.8, 0.04, 0.55);                  // headboard
    s.points_of_interest.push_back(o + Eigen::Vector3d(0, 0, 0.5));
  }
  if (find_spot(2.0, 0.9, true, o, yaw)) {  // sofa
    const Material m = b.material(kSofa);
    part(kSofa, m, o, yaw, 0, 0.05, 0.22, 1.0, 0.4, 0.22);
    part(kSofa, m, o, yaw, 0, -0.35, 0.6, 1.0, 0.1, 0.3);
    part(kSofa, m, o, yaw, -0.92, 0.05, 0.55, 0.08, 0.4, 0.12);
    part(kSofa, m, o, yaw, 0.92, 0.05, 0.55, 0.08, 0.4, 0.12);
    s.points_of_interest.push_back(o + Eigen::Vector3d(0, 0, 0.5));
  }
  const int cabinets = rng.integer(1, 3);
  for (int i = 0; i < cabinets; ++i) {  // furniture: cabinets, shelves, dressers
    const double w = rng.uniform(0.6, 1.6), d = rng.uniform(0.35, 0.55), h = rng.uniform(0.5, 2.0);
    if (!find_spot(w, d, true, o, yaw)) continue;
    const Material m = b.material(kFurniture);
    part(kFurniture, m, o, yaw, 0, 0, h / 2, w / 2, d / 2, h / 2);
    if (h < 1.0 && rng.chance(0.6)) {  // a TV on a low cabinet
      const double tw = std::min(w * 0.9, rng.uniform(0.6, 1.1));
      part(kTv, b.material(kTv), o, yaw, 0, 0, h + tw * 0.3, tw / 2, 0.03, tw * 0.3);
    } else {
      small_items(o, yaw, h, w, d, rng.integer(1, 4));
    }
    s.points_of_interest.push_back(o + Eigen::Vector3d(0, 0, h / 2));
  }
  const bool has_tv =
      std::any_of(s.boxes.begin(), s.boxes.end(), [](const Box& x) { return x.label == kTv; });
  if (!has_tv) {  // a wall-mounted TV
    const int w = rng.integer(0, 3);
    const double len = w < 2 ? Y : X, tw = rng.uniform(0.7, 1.2);
    const double at = rng.uniform(1.1, 1.4), along = rng.uniform(tw / 2 + 0.3, len - tw / 2 - 0.3);
    auto [c, h] = on_wall(w, along, at, tw, tw * 0.58, 0.04);
    b.box(kTv, c, h, 0, b.material(kTv));
  }
  if (find_spot(1.4, 0.9, false, o, yaw)) {  // table and chairs
    const Material m = b.material(kTable);
    const double top = rng.uniform(0.7, 0.78);
    part(kTable, m, o, yaw, 0, 0, top - 0.025, 0.7, 0.45, 0.025);
    for (int sx : {-1, 1})
      for (int sy : {-1, 1})
        part(kTable, m, o, yaw, sx * 0.63, sy * 0.38, (top - 0.05) / 2, 0.03, 0.03,
             (top - 0.05) / 2);
    small_items(o, yaw, top, 1.4, 0.9, rng.integer(1, 4));
    const int chairs = rng.integer(1, 4);
    const Material cm = b.material(kChair);
    for (int i = 0; i < chairs; ++i) {
      const double side = (i % 2 ? 1 : -1), along = (i < 2 ? -0.3 : 0.3);
      const double cyaw = yaw + (side > 0 ? kPi : 0);
      const Eigen::Vector3d co = Builder::place(o, yaw, along, side * 0.75, 0);
      part(kChair, cm, co, cyaw, 0, 0, 0.45, 0.22, 0.22, 0.025);
      part(kChair, cm, co, cyaw, 0, -0.2, 0.75, 0.22, 0.02, 0.28);
      for (int sx : {-1, 1})
        for (int sy : {-1, 1})
          part(kChair, cm, co, cyaw, sx * 0.19, sy * 0.19, 0.21, 0.02, 0.02, 0.21);
    }
    s.points_of_interest.push_back(o + Eigen::Vector3d(0, 0, top));
  }
  // Objects on the floor (boxes, bins, plants).
  for (int i = 0; i < rng.integer(1, 4); ++i) {
    const double w = rng.uniform(0.2, 0.5), h = rng.uniform(0.2, 0.7);
    if (!find_spot(w, w, rng.chance(0.5), o, yaw)) continue;
    const double turn = rng.uniform(-0.5, 0.5);
    const Material look = b.material(kObjects);
    part(kObjects, look, o, yaw + turn, 0, 0, h / 2, w / 2, w / 2, h / 2);
  }
  // Thin clutter an annotator would leave unlabelled: cables, rods, stacked junk.
  for (int i = 0; i < rng.integer(4, 10); ++i) {
    const bool vertical = rng.chance(0.5);
    const double cz = vertical ? rng.uniform(0.3, 0.8) : rng.uniform(0.005, 0.02);
    const double cy = rng.uniform(0.3, Y - 0.3), cx = rng.uniform(0.3, X - 0.3);
    const Eigen::Vector3d c(cx, cy, cz);
    const Eigen::Vector3d h = vertical ? Eigen::Vector3d(0.015, 0.015, c.z())
                                       : Eigen::Vector3d(rng.uniform(0.3, 1.0), 0.008, 0.006);
    const Material look = material_for(kVoid, rng);
    b.box(kVoid, c, h, rng.uniform(0, kPi), look);
  }
  // Unidentifiable junk piles and bags by the walls: also left unlabelled.
  for (int i = 0; i < rng.integer(4, 7); ++i) {
    const double w = rng.uniform(0.3, 0.8), h = rng.uniform(0.2, 0.7);
    if (!find_spot(w, w * rng.uniform(0.6, 1.0), true, o, yaw)) continue;
    part(kVoid, material_for(kVoid, rng), o, yaw, 0, 0, h / 2, w / 2, w * 0.4, h / 2);
  }
  s.lights.push_back({{X * rng.uniform(0.3, 0.7), Y * rng.uniform(0.3, 0.7), Z - 0.1},
                      float(rng.uniform(0.8, 1.1))});
  if (rng.chance(0.6))
    s.lights.push_back({{X * rng.uniform(0.1, 0.9), Y * rng.uniform(0.1, 0.9), Z - 0.3},
                        float(rng.uniform(0.3, 0.6))});
  s.ambient = float(rng.uniform(0.3, 0.45));
  if (s.points_of_interest.empty()) s.points_of_interest.push_back({X / 2, Y / 2, 0.8});
  return s;
}

}  // namespace mvcnet::data::synth
