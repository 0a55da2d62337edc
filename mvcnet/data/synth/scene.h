// A procedural indoor room: walls, floor, ceiling, windows and pictures on the walls,
// and furniture and objects of every class, each instance with its own colour and
// texture. Everything is a box (the room seen from inside, objects rotated about the
// vertical axis), which keeps ray casting exact and fast.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace mvcnet::data::synth {

// The 13 classes in the project's order (0 = void): the order of shared/data's label
// files and of model::nyu13_class_names().
enum Label : uint8_t {
  kVoid = 0,
  kBed = 1,
  kBooks = 2,
  kCeiling = 3,
  kChair = 4,
  kFloor = 5,
  kFurniture = 6,
  kObjects = 7,
  kPicture = 8,
  kSofa = 9,
  kTable = 10,
  kTv = 11,
  kWall = 12,
  kWindow = 13,
};
constexpr int kNumClasses = 13;

enum class Pattern : uint8_t { kFlat, kStripes, kChecker, kNoise, kGrain };

struct Material {
  Eigen::Vector3f albedo{0.5f, 0.5f, 0.5f};   // linear RGB in [0, 1]
  Eigen::Vector3f albedo2{0.4f, 0.4f, 0.4f};  // second colour of the pattern
  Pattern pattern = Pattern::kFlat;
  float scale = 0.1f;      // pattern period in metres
  bool emissive = false;   // windows: daylight, not shaded
  bool absorbing = false;  // dark, IR-absorbing surface: the depth sensor loses it
};

// A box of half extents `half` centred at `centre`, rotated by `yaw` about +z (world
// z is up).
struct Box {
  Eigen::Vector3d centre, half;
  double yaw = 0;
  Label label = kVoid;
  uint32_t instance = 0;
  Material material;
};

struct Light {
  Eigen::Vector3d position;
  float intensity = 1.0f;
};

struct Scene {
  Eigen::Vector3d room_size;  // the room is [0, x] x [0, y] x [0, z]
  Material floor, ceiling;
  std::vector<Material> walls;  // x = 0, x = max, y = 0, y = max
  std::vector<Box> boxes;
  std::vector<Light> lights;
  float ambient = 0.35f;
  std::vector<Eigen::Vector3d> points_of_interest;  // furniture centres the camera looks at
};

// The same seed gives the same scene, on every machine.
Scene generate_scene(uint64_t seed);

}  // namespace mvcnet::data::synth
