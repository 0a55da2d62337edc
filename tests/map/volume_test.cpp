// The one-pass volume against independent computations: the 16-bit log-probabilities
// against float64 sums within their stated bound, its maps against ReferenceVolume's (the
// first implementation), and its map file: save -> load -> continue equals one run, byte
// for byte, and damaged files are errors naming them.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "mvcnet/data/synth/dataset_writer.h"
#include "mvcnet/data/synth/renderer.h"
#include "mvcnet/data/synth/scene.h"
#include "mvcnet/data/synth/trajectory.h"
#include "mvcnet/map/quantised_log.h"
#include "mvcnet/map/reference_volume.h"
#include "mvcnet/map/semantic_volume.h"

namespace mvcnet {
namespace {

namespace fs = std::filesystem;
using map::QuantisedLog;

std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::vector<std::string> class_names() {
  std::vector<std::string> names;
  for (int k = 1; k <= data::synth::kNumClasses; ++k) names.push_back("class " + std::to_string(k));
  return names;
}

struct TempDir {
  fs::path path;
  TempDir() {
    path =
        fs::temp_directory_path() /
        ("mvcnet_volume_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + std::to_string(std::random_device{}()));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(QuantisedLogTest, EveryLookupIsWithinItsBoundOfTheLogarithm) {
  for (const double floor : {1e-4, 1e-30}) {
    const QuantisedLog log(floor);
    const double lowest = std::max(floor, std::exp(QuantisedLog::kMin * QuantisedLog::kStep));
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> exponent(std::log(lowest) - 2, 0.0);
    double worst = 0;
    for (int i = 0; i < 200000; ++i) {
      const float p = float(std::exp(exponent(rng)));
      const double expected = std::log(std::max(double(p), lowest));
      worst = std::max(worst, std::abs(log(p) * QuantisedLog::kStep - expected));
    }
    EXPECT_LE(worst, QuantisedLog::kErrorPerView) << floor;
    EXPECT_GT(worst, QuantisedLog::kStep / 4) << floor;  // the bound is not loose by far
    EXPECT_EQ(log(1.0f), 0);
    EXPECT_EQ(log(1.00005f), 0);  // mvcnet-fuse's sums may pass 1 by rounding
    EXPECT_EQ(log(0.0f), log(float(lowest)));
  }
}

// A plane seen by `views` views of random class probabilities: each voxel's quantised
// log-posterior ratios against float64 sums of the same logarithms.
void expect_within_bound(int K, int views) {
  const geometry::Pinhole camera{60, 60, 15.5, 11.5, 32, 24};
  const cv::Mat depth(24, 32, CV_32F, cv::Scalar(1.0));
  const int P = 32 * 24;
  map::VolumeOptions o;
  map::SemanticVolume volume(o, K);
  std::mt19937 rng(static_cast<uint32_t>(K));
  std::gamma_distribution<double> gamma(0.3);  // peaked distributions, some near the floor
  std::vector<std::vector<double>> sums(size_t(P), std::vector<double>(size_t(K), 0.0));
  // Classes that came near the range's floor at some view (the bound holds until then).
  std::vector<std::vector<bool>> clamped(size_t(P), std::vector<bool>(size_t(K), false));
  const double bound = 2 * views * QuantisedLog::kErrorPerView;
  for (int n = 0; n < views; ++n) {
    std::vector<float> probs(size_t(K * P));
    for (int i = 0; i < P; ++i) {
      std::vector<double> g(static_cast<size_t>(K));
      double total = 0;
      for (auto& x : g) total += x = gamma(rng) + 1e-12;
      for (int k = 0; k < K; ++k) {
        probs[size_t(k * P + i)] = float(g[size_t(k)] / total);
        sums[size_t(i)][size_t(k)] +=
            std::log(std::max(double(probs[size_t(k * P + i)]), o.probability_floor));
      }
    }
    volume.integrate({depth, camera, geometry::Pose::Identity(), probs.data(), 24, 32}, "view");
    for (int i = 0; i < P; ++i) {
      const auto& s = sums[size_t(i)];
      const double best = *std::max_element(s.begin(), s.end());
      for (int k = 0; k < K; ++k)
        if (s[size_t(k)] - best < QuantisedLog::kMin * QuantisedLog::kStep + bound)
          clamped[size_t(i)][size_t(k)] = true;
    }
  }
  // The voxel on the optical axis of pixel (u, v), just behind the plane.
  double worst = 0;
  int checked = 0;
  for (int v = 2; v < 22; v += 3)
    for (int u = 2; u < 30; u += 3) {
      const Eigen::Vector3d point((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
      const Eigen::Vector3i voxel = volume.voxel_of(point * 1.005);
      const Eigen::Vector3d centre = (voxel.cast<double>().array() + 0.5) * o.voxel_size;
      // Only voxels whose centre projects onto this pixel took its probabilities.
      if (int(std::floor(camera.fx * centre.x() / centre.z() + camera.cx + 0.5)) != u ||
          int(std::floor(camera.fy * centre.y() / centre.z() + camera.cy + 0.5)) != v)
        continue;
      const auto post = volume.posterior(voxel);
      ASSERT_EQ(post.observations, views);
      const auto& s = sums[size_t(v * 32 + u)];
      const int best = int(std::max_element(s.begin(), s.end()) - s.begin());
      for (int k = 0; k < K; ++k) {
        if (clamped[size_t(v * 32 + u)][size_t(k)]) continue;
        const double exact = s[size_t(k)] - s[size_t(best)];
        const double ours = post.log_probability[size_t(k)] - post.log_probability[size_t(best)];
        worst = std::max(worst, std::abs(ours - exact));
      }
      ++checked;
    }
  EXPECT_GT(checked, 10) << K;
  EXPECT_LE(worst, bound) << K << " classes, " << views << " views";
}

// 13 classes take the vectorised path, 40 the compiled-in scalar one, 5 the generic one.
TEST(SemanticVolumeQuantisation, ManyViewsStayWithinTheBoundOfFloat64Sums) {
  for (const int views : {1, 6, 40}) {
    expect_within_bound(13, views);
    expect_within_bound(40, views);
    expect_within_bound(5, views);
  }
}

// A synthetic room's views, for the comparisons below.
struct RoomViews {
  data::synth::Scene scene = data::synth::generate_scene(11);
  geometry::Pinhole camera = data::synth::synthetic_camera(160, 120);
  std::vector<data::synth::RenderedFrame> frames;
  std::vector<std::vector<float>> probabilities;
  std::vector<geometry::Pose> poses;
  RoomViews(int n) {
    const data::synth::RayCaster caster(scene);
    const auto trajectory = data::synth::make_trajectory(scene, 4 * n, 30, 11);
    for (int i = 0; i < n; ++i) {
      poses.push_back(trajectory[size_t(4 * i)]);
      frames.push_back(data::synth::render(scene, caster, poses.back(), camera, {}, uint64_t(i)));
      const cv::Mat& labels = frames.back().labels;
      const int K = data::synth::kNumClasses, P = int(labels.total());
      std::vector<float> p(size_t(K * P), 0.2f / (K - 1));
      for (int j = 0; j < P; ++j) {
        const int l = labels.data[j];
        // A view that is sometimes wrong: every 5th view calls everything class 1.
        const int said = i % 5 == 4 ? 1 : l;
        if (said >= 1 && said <= K) p[size_t((said - 1) * P + j)] = 0.8f;
      }
      probabilities.push_back(std::move(p));
    }
  }
  map::MapView view(size_t i) const {
    return {frames[i].depth,         camera,        poses[i],
            probabilities[i].data(), camera.height, camera.width};
  }
};

TEST(SemanticVolumeVsReference, TheSameRoomGivesTheSameLabelsAndLessMemory) {
  const RoomViews room(8);
  map::VolumeOptions o;
  map::SemanticVolume ours(o, data::synth::kNumClasses);
  map::ReferenceVolume reference(o, data::synth::kNumClasses);
  for (size_t i = 0; i < room.frames.size(); ++i) {
    ours.integrate(room.view(i), "view " + std::to_string(i));
    reference.integrate(room.view(i), "view " + std::to_string(i));
  }
  // Labels: each volume's lookup at the reference mesh's vertices.
  const auto mesh = reference.extract_mesh();
  ASSERT_GT(mesh.positions.size(), 5000u);
  auto a = mesh, b = mesh;
  reference.label_any_mesh(a, o.voxel_size);
  ours.label_any_mesh(b, o.voxel_size);
  int64_t same = 0, labelled = 0;
  for (size_t i = 0; i < a.labels.size(); ++i)
    if (a.labels[i] > 0) ++labelled, same += a.labels[i] == b.labels[i];
  EXPECT_GT(labelled, int64_t(mesh.positions.size()) * 99 / 100);
  EXPECT_GE(double(same), 0.999 * double(labelled)) << same << " of " << labelled;
  // Geometry: the same surface (both are Open3D's marching cubes on the same lattice).
  const auto own = ours.extract_mesh();
  EXPECT_NEAR(double(own.positions.size()), double(mesh.positions.size()),
              0.01 * double(mesh.positions.size()));
  // Memory: the same observed voxels in far fewer bytes.
  const auto so = ours.statistics(), sr = reference.statistics();
  // (The same voxels but a few at a pixel's rounding boundary: ours projects in float32.)
  EXPECT_NEAR(double(so.label_voxels), double(sr.label_voxels), 1e-4 * double(sr.label_voxels));
  EXPECT_LT(so.tsdf_bytes + so.label_bytes, (sr.tsdf_bytes + sr.label_bytes) / 3);
}

TEST(SemanticVolumeFile, SaveLoadAndContinueEqualsOneRunByteForByte) {
  const RoomViews room(8);
  const TempDir dir;
  map::VolumeOptions o;
  o.voxel_size = 0.03;
  const std::vector<std::string> classes = class_names();
  std::vector<std::string> names;
  for (size_t i = 0; i < room.frames.size(); ++i) names.push_back("kf" + std::to_string(i));

  map::SemanticVolume one(o, data::synth::kNumClasses);
  for (size_t i = 0; i < room.frames.size(); ++i) one.integrate(room.view(i), names[i]);
  const std::string whole = (dir.path / "whole.mvcmap").string();
  one.save(whole, classes, names);

  map::SemanticVolume first(o, data::synth::kNumClasses);
  for (size_t i = 0; i < 3; ++i) first.integrate(room.view(i), names[i]);
  const std::string part = (dir.path / "part.mvcmap").string();
  first.save(part, classes, {names.begin(), names.begin() + 3});
  std::vector<std::string> read_classes, read_views;
  auto resumed = map::SemanticVolume::load(part, &read_classes, &read_views);
  EXPECT_EQ(read_classes, classes);
  EXPECT_EQ(read_views, std::vector<std::string>(names.begin(), names.begin() + 3));
  EXPECT_EQ(resumed->options().voxel_size, 0.03);
  for (size_t i = 3; i < room.frames.size(); ++i) resumed->integrate(room.view(i), names[i]);
  const std::string continued = (dir.path / "continued.mvcmap").string();
  resumed->save(continued, classes, names);
  const std::string a = read_bytes(whole), b = read_bytes(continued);
  ASSERT_GT(a.size(), 100000u);
  EXPECT_TRUE(a == b) << a.size() << " vs " << b.size() << " bytes";
  const auto m1 = one.extract_mesh(), m2 = resumed->extract_mesh();
  EXPECT_EQ(m1.positions, m2.positions);
  EXPECT_EQ(m1.labels, m2.labels);
  EXPECT_EQ(m1.confidence, m2.confidence);
}

// mvcnet-live's split: each view's depth when it is tracked, its labels later, other
// views' depth passes between them. The same map file as one pass per view.
TEST(SemanticVolumeSplitPasses, DepthNowLabelsLaterEqualsOnePass) {
  const RoomViews room(6);
  const TempDir dir;
  map::VolumeOptions o;
  const std::vector<std::string> classes = class_names();
  std::vector<std::string> names;
  for (size_t i = 0; i < room.frames.size(); ++i) names.push_back("kf" + std::to_string(i));
  map::SemanticVolume one(o, data::synth::kNumClasses), split(o, data::synth::kNumClasses);
  for (size_t i = 0; i < room.frames.size(); ++i) one.integrate(room.view(i), names[i]);
  // Labels trail the depth by two views.
  for (size_t i = 0; i < room.frames.size() + 2; ++i) {
    if (i < room.frames.size()) split.integrate_depth(room.view(i), names[i]);
    if (i >= 2) split.integrate_labels(room.view(i - 2), names[i - 2]);
  }
  one.save((dir.path / "one.mvcmap").string(), classes, names);
  split.save((dir.path / "split.mvcmap").string(), classes, names);
  const std::string a = read_bytes((dir.path / "one.mvcmap").string()),
                    b = read_bytes((dir.path / "split.mvcmap").string());
  ASSERT_GT(a.size(), 100000u);
  EXPECT_TRUE(a == b) << a.size() << " vs " << b.size() << " bytes";
  // Without the label passes the labels are missing (the test can tell the two apart).
  map::SemanticVolume depth_only(o, data::synth::kNumClasses);
  for (size_t i = 0; i < room.frames.size(); ++i) depth_only.integrate_depth(room.view(i), names[i]);
  EXPECT_EQ(depth_only.statistics().label_voxels, 0);
  EXPECT_GT(split.statistics().label_voxels, 0);
  map::MapView no_labels = room.view(0);
  no_labels.probabilities = nullptr;
  EXPECT_THROW(split.integrate_labels(no_labels, "view 0"), std::invalid_argument);
}

TEST(SemanticVolumeFile, DamagedFilesAreErrorsNamingThem) {
  const RoomViews room(2);
  const TempDir dir;
  map::SemanticVolume volume(map::VolumeOptions{}, data::synth::kNumClasses);
  volume.integrate(room.view(0), "kf0");
  const std::string good = (dir.path / "good.mvcmap").string();
  volume.save(good, class_names(), {"kf0"});
  const std::string bytes = read_bytes(good);
  auto flipped = [&](size_t at) {
    std::string b = bytes;
    b[at] = char(b[at] ^ 0x10);
    return b;
  };
  std::string wrong_version = bytes;
  wrong_version[8] = 2;
  // Found by the fuzzer: a count of class names of 2^28 (with a checksum made to match)
  // was allocated before it was compared with the class count.
  std::string many_names = bytes;
  const uint32_t huge = 1u << 28;
  std::memcpy(many_names.data() + 60, &huge, 4);
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i + 8 < many_names.size(); ++i)
    h = (h ^ uint8_t(many_names[i])) * 1099511628211ull;
  std::memcpy(many_names.data() + many_names.size() - 8, &h, 8);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"empty", ""},
      {"magic", "NOTAMAP!" + bytes.substr(8)},
      {"version", wrong_version},
      {"cut in the header", bytes.substr(0, 40)},
      {"cut by one byte", bytes.substr(0, bytes.size() - 1)},
      {"cut in half", bytes.substr(0, bytes.size() / 2)},
      {"extended", bytes + "x"},
      {"a flipped settings byte", flipped(20)},
      {"a flipped block byte", flipped(bytes.size() / 2)},
      {"a flipped checksum byte", flipped(bytes.size() - 3)},
      {"2^28 class names", many_names},
  };
  for (const auto& [name, content] : cases) {
    const std::string path = (dir.path / ("bad " + name + ".mvcmap")).string();
    write_bytes(path, content);
    try {
      map::SemanticVolume::load(path);
      ADD_FAILURE() << name << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << name << ": " << e.what();
    }
  }
  try {
    map::SemanticVolume::load((dir.path / "bad 2^28 class names.mvcmap").string());
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("names 268435456 classes for 13"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(map::SemanticVolume::load((dir.path / "missing.mvcmap").string()),
               std::runtime_error);
  EXPECT_THROW(map::SemanticVolume::load(dir.path.string()), std::runtime_error);
  // A save never leaves a half-written file: the old one stays until the new one is whole.
  EXPECT_THROW(volume.save((dir.path / "nofolder" / "x.mvcmap").string(), class_names(), {}),
               std::runtime_error);
  EXPECT_THROW(volume.save(good, {"one class"}, {}), std::invalid_argument);
  EXPECT_EQ(read_bytes(good), bytes);
}

// The fuzzer's seed (tests/fuzz/corpus/volume_file/one_block.mvcmap) was written by a
// Python script from volume_file.h's description alone: reading it checks the format as
// documented, independently of save().
TEST(SemanticVolumeFile, AFileWrittenFromTheDocumentedFormatReads) {
  std::vector<std::string> classes, views;
  const auto volume = map::SemanticVolume::load(
      std::string(MVCNET_SOURCE_DIR) + "/tests/fuzz/corpus/volume_file/one_block.mvcmap", &classes,
      &views);
  EXPECT_EQ(classes, (std::vector<std::string>{"floor", "wall"}));
  EXPECT_EQ(views, std::vector<std::string>{"scene_000_1.000000"});
  EXPECT_DOUBLE_EQ(volume->options().voxel_size, 0.05);
  EXPECT_DOUBLE_EQ(volume->options().truncation, 0.1);
  const auto s = volume->statistics();
  EXPECT_EQ(s.label_blocks, 1);
  EXPECT_EQ(s.label_voxels, 512);
  // Block (0, 0, 2): voxels z = 16..23; every voxel's labels are (0, -100 steps).
  const auto post = volume->posterior({3, 4, 20});
  ASSERT_EQ(post.observations, 1);
  const double ratio = post.log_probability[1] - post.log_probability[0];
  EXPECT_NEAR(ratio, -100 * QuantisedLog::kStep, 1e-12);
  EXPECT_TRUE(volume->posterior({3, 4, 24}).log_probability.empty());  // the next block
  // The TSDF: +0.5 in the first 256 voxels (z = 16..19), -0.5 after: a surface at z = 20.
  const auto mesh = volume->extract_mesh();
  ASSERT_FALSE(mesh.positions.empty());
  for (const auto& p : mesh.positions) EXPECT_NEAR(p.z(), 20 * 0.05, 1e-5);
}

// Extraction a chunk at a time gives the mesh and points of extraction in one piece (a
// chunk bigger than the map): the same triangles (as position triples), vertices, points
// and labels, for chunks from one block up.
TEST(SemanticVolumeExtraction, AnyChunkSizeGivesTheSameMeshAndPoints) {
  const RoomViews room(4);
  map::VolumeOptions o;
  o.voxel_size = 0.04;
  map::SemanticVolume volume(o, data::synth::kNumClasses);
  for (size_t i = 0; i < room.frames.size(); ++i) volume.integrate(room.view(i), "view");
  using Triangle = std::array<std::array<float, 3>, 3>;
  auto triangles = [](const io::LabelledMesh& m) {
    std::vector<Triangle> out;
    for (const auto& t : m.triangles) {
      Triangle x;
      for (int k = 0; k < 3; ++k) {
        const auto& p = m.positions[size_t(t[k])];
        x[size_t(k)] = {p.x(), p.y(), p.z()};
      }
      std::rotate(x.begin(), std::min_element(x.begin(), x.end()), x.end());  // keep winding
      out.push_back(x);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  auto points = [](const io::LabelledMesh& m) {
    std::vector<std::array<float, 7>> out;
    for (size_t i = 0; i < m.positions.size(); ++i)
      out.push_back({m.positions[i].x(), m.positions[i].y(), m.positions[i].z(),
                     m.normals.empty() ? 0.f : m.normals[i].x(),
                     m.normals.empty() ? 0.f : m.normals[i].y(),
                     m.normals.empty() ? 0.f : m.normals[i].z(), float(m.labels[i])});
    std::sort(out.begin(), out.end());
    return out;
  };
  const auto whole = volume.extract_mesh(1 << 20);
  const auto whole_points = volume.extract_points(1 << 20);
  ASSERT_GT(whole.triangles.size(), 5000u);
  ASSERT_GT(whole_points.positions.size(), 2000u);
  const auto expected = triangles(whole);
  const auto expected_points = points(whole_points);
  for (const int chunk : {1, 2, 8}) {
    const auto mesh = volume.extract_mesh(chunk);
    EXPECT_EQ(mesh.positions.size(), whole.positions.size()) << chunk;
    EXPECT_TRUE(triangles(mesh) == expected) << chunk;
    std::vector<int32_t> a = mesh.labels, b = whole.labels;
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    EXPECT_EQ(a, b) << chunk;
    EXPECT_TRUE(points(volume.extract_points(chunk)) == expected_points) << chunk;
  }
}

}  // namespace
}  // namespace mvcnet
