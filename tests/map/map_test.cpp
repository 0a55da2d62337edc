// The semantic map against known answers: exact depth of a box in a room gives geometry
// within half a voxel and the right label on every surface voxel; contradicting views
// resolve as the Bayesian rule says; mvcnet-map's job end to end on the synthetic world
// (files Open3D opens, scores, errors naming the file).
#include <gtest/gtest.h>
#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/PointCloudIO.h>
#include <open3d/io/TriangleMeshIO.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "../common/documented_defaults.h"
#include "../common/synthetic_world.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/data/synth/renderer.h"
#include "mvcnet/data/synth/scene_mesh.h"
#include "mvcnet/eval/vertex_labels.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/npy.h"
#include "mvcnet/io/npy_floats.h"
#include "mvcnet/io/palette.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/map/build_map.h"
#include "mvcnet/map/map_scores.h"
#include "mvcnet/map/memory_estimate.h"
#include "mvcnet/map/quantised_log.h"
#include "mvcnet/map/semantic_volume.h"

namespace mvcnet {
namespace {
namespace fs = std::filesystem;
using data::synth::Label;

// Camera to world, looking from `eye` at `target`, world z up (x right, y down).
geometry::Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() << x, z.cross(x), z;
  T.translation() = eye;
  return T;
}

// Probabilities [K, H, W]: `p` on each pixel's label, the rest shared by the other classes.
std::vector<float> confident_probabilities(const cv::Mat& labels, int K, float p) {
  const int64_t P = labels.total();
  std::vector<float> out(size_t(K * P), (1 - p) / (K - 1));
  for (int64_t i = 0; i < P; ++i) {
    const int l = labels.data[i];
    if (l >= 1 && l <= K)
      out[size_t((l - 1) * P + i)] = p;
    else  // void: no class preferred
      for (int k = 0; k < K; ++k) out[size_t(k * P + i)] = 1.0f / K;
  }
  return out;
}

// Distance from p to the mesh and the label of the nearest face.
std::pair<double, int> nearest_face(const io::LabelledMesh& truth, const Eigen::Vector3d& p) {
  double best = 1e30;
  int label = 0;
  for (const auto& t : truth.triangles) {
    const double d =
        (map::closest_point_on_triangle(p, truth.positions[size_t(t[0])].cast<double>(),
                                        truth.positions[size_t(t[1])].cast<double>(),
                                        truth.positions[size_t(t[2])].cast<double>()) -
         p)
            .norm();
    if (d < best) best = d, label = truth.labels[size_t(t[0])];
  }
  return {best, label};
}

// Distance from p to the nearest face whose label is not `label`.
double distance_to_other_label(const io::LabelledMesh& truth, const Eigen::Vector3d& p, int label) {
  double best = 1e30;
  for (const auto& t : truth.triangles)
    if (truth.labels[size_t(t[0])] != label)
      best = std::min(
          best, (map::closest_point_on_triangle(p, truth.positions[size_t(t[0])].cast<double>(),
                                                truth.positions[size_t(t[1])].cast<double>(),
                                                truth.positions[size_t(t[2])].cast<double>()) -
                 p)
                    .norm());
  return best;
}

TEST(ClosestPointTest, AgreesWithDenseSamplingOfTheTriangle) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)),
        c(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p = 2 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const Eigen::Vector3d q = map::closest_point_on_triangle(p, a, b, c);
    // q lies on the triangle (barycentric coordinates in [0, 1]) ...
    Eigen::Matrix<double, 3, 2> E;
    E << b - a, c - a;
    const Eigen::Vector2d w = E.colPivHouseholderQr().solve(q - a);
    EXPECT_GE(w.minCoeff(), -1e-9);
    EXPECT_LE(w.sum(), 1 + 1e-9);
    EXPECT_NEAR((a + E * w - q).norm(), 0, 1e-9);
    // ... and no sample of it is closer.
    double sampled = 1e30;
    const int n = 200;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j)
        sampled = std::min(sampled,
                           (a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n) - p).norm());
    EXPECT_LE((q - p).norm(), sampled + 1e-12);
    EXPECT_GE((q - p).norm(), sampled - 0.02);
  }
}

// A room with one rotated table, seen with exact depth from four places.
class BoxRoomTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto& s = scene();
    s.room_size = {4, 3, 2.5};
    s.walls.assign(4, data::synth::Material{});
    s.lights.push_back({{2, 1.5, 2.4}, 1.0f});
    data::synth::Box box;
    box.centre = {2.0, 1.5, 0.4};
    box.half = {0.45, 0.3, 0.4};
    box.yaw = 0.4;
    box.label = data::synth::kTable;
    s.boxes.push_back(box);
  }
  static data::synth::Scene& scene() {
    static data::synth::Scene s;
    return s;
  }
};

TEST_F(BoxRoomTest, ExactDepthGivesGeometryWithinHalfAVoxelAndTheRightLabels) {
  const auto& s = scene();
  const data::synth::RayCaster caster(s);
  const auto camera = data::synth::synthetic_camera(320, 240);
  map::VolumeOptions o;
  o.voxel_size = 0.02;
  o.truncation = 0.06;
  // Surfaces farther than 3 m are seen at grazing angles from these places, where the
  // projective TSDF's nearest-pixel depth is off by up to half a pixel's depth change
  // (about a voxel at 320x240; measured in docs/benchmarks.md).
  o.depth_max = 3.0;
  map::SemanticVolume volume(o, data::synth::kNumClasses);
  std::vector<map::LabelledView> views;
  for (const Eigen::Vector3d& eye :
       {Eigen::Vector3d(0.6, 0.5, 1.6), Eigen::Vector3d(3.4, 0.5, 1.5),
        Eigen::Vector3d(3.4, 2.5, 1.7), Eigen::Vector3d(0.6, 2.5, 1.4)}) {
    const auto T = look_at(eye, {2.0, 1.5, 0.3});
    const auto frame = data::synth::render(s, caster, T, camera, {}, 1);
    const auto probs = confident_probabilities(frame.labels, data::synth::kNumClasses, 0.9f);
    volume.integrate({frame.depth_true, camera, T, probs.data(), camera.height, camera.width},
                     "view");
    views.push_back({map::depth_in_range(frame.depth_true, o), frame.labels, camera, T});
  }
  const auto truth = data::synth::scene_mesh(s);
  const auto mesh = volume.extract_mesh();
  ASSERT_GT(mesh.positions.size(), 5000u);
  double worst = 0;
  int64_t wrong = 0, checked = 0, within_half = 0;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Eigen::Vector3d p = mesh.positions[i].cast<double>();
    const auto [d, label] = nearest_face(truth, p);
    worst = std::max(worst, d);
    within_half += d <= o.voxel_size / 2;
    // Labels are checked away from where two classes meet: a voxel within the
    // truncation band of another class's surface also receives its pixels' evidence.
    if (distance_to_other_label(truth, p, label) < 2 * o.truncation) continue;
    ++checked;
    wrong += mesh.labels[i] != label;
  }
  // Behind the box's silhouette, voxels seen past its edge in one view (in front of the
  // floor) and behind it in another form a zero crossing of their own: the projective
  // TSDF's known artefact. It costs 1.5% of the vertices, at most 1.6 voxels away.
  EXPECT_GE(within_half, int64_t(mesh.positions.size()) * 98 / 100);
  EXPECT_LE(worst, 2 * o.voxel_size);
  EXPECT_GT(checked, int64_t(mesh.positions.size()) / 2);
  EXPECT_EQ(wrong, 0);

  // Every observed voxel whose centre lies on the surface has its face's label.
  int64_t surface_voxels = 0, wrong_voxels = 0;
  const Eigen::Vector3d lo(-0.1, -0.1, -0.1), hi = s.room_size + Eigen::Vector3d::Constant(0.1);
  const Eigen::Vector3i vlo = volume.voxel_of(lo), vhi = volume.voxel_of(hi);
  for (int z = vlo.z(); z <= vhi.z(); ++z)
    for (int y = vlo.y(); y <= vhi.y(); ++y)
      for (int x = vlo.x(); x <= vhi.x(); ++x) {
        const auto post = volume.posterior({x, y, z});
        if (post.log_probability.empty()) continue;
        const Eigen::Vector3d c = (Eigen::Vector3d(x, y, z).array() + 0.5) * o.voxel_size;
        // The nearest face is a cheap test first: most voxels are far inside the band.
        const auto [d, label] = nearest_face(truth, c);
        if (d > o.voxel_size / 2 || distance_to_other_label(truth, c, label) < 2 * o.truncation)
          continue;
        ++surface_voxels;
        const int best =
            int(std::max_element(post.log_probability.begin(), post.log_probability.end()) -
                post.log_probability.begin());
        wrong_voxels += best + 1 != label;
      }
  EXPECT_GT(surface_voxels, 1000);
  EXPECT_EQ(wrong_voxels, 0);

  // The scores against the views and against the truth agree with this.
  map::EvaluateOptions e;
  const auto v = map::score_against_views(mesh, views, data::synth::kNumClasses, e);
  EXPECT_GT(v.scored, int64_t(mesh.positions.size()) * 9 / 10);
  EXPECT_GT(v.scores.pixel_accuracy, 0.97);
  const auto g = map::score_against_surface(mesh, truth, views, data::synth::kNumClasses, e);
  EXPECT_LE(g.mean_distance, o.voxel_size / 4);
  EXPECT_GT(g.completeness, 0.97);
  EXPECT_GT(g.labels.pixel_accuracy, 0.97);
}

TEST_F(BoxRoomTest, ExactDepthOfAPlaneGivesEveryVertexWithinHalfAVoxelAndItsLabel) {
  // The floor alone, from straight above and tilted by 30 degrees: no silhouette.
  auto s = scene();
  s.boxes.clear();
  const data::synth::RayCaster caster(s);
  const auto camera = data::synth::synthetic_camera(320, 240);
  map::VolumeOptions o;
  o.depth_max = 2.2;  // the floor only, not the walls at the tilted view's top
  map::SemanticVolume volume(o, data::synth::kNumClasses);
  for (const auto& [eye, target] :
       {std::pair{Eigen::Vector3d(2.0, 1.5, 1.5), Eigen::Vector3d(2.01, 1.5, 0)},
        std::pair{Eigen::Vector3d(2.0, 0.8, 1.4),
                  Eigen::Vector3d(2.0, 0.8 + 1.4 * std::tan(0.5236), 0)}}) {
    const auto T = look_at(eye, target);
    const auto frame = data::synth::render(s, caster, T, camera, {}, 1);
    const auto probs = confident_probabilities(frame.labels, data::synth::kNumClasses, 0.9f);
    volume.integrate({frame.depth_true, camera, T, probs.data(), camera.height, camera.width},
                     "view");
  }
  const auto mesh = volume.extract_mesh();
  ASSERT_GT(mesh.positions.size(), 2000u);
  double worst = 0;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    worst = std::max(worst, double(std::abs(mesh.positions[i].z())));
    ASSERT_EQ(mesh.labels[i], data::synth::kFloor) << i;
  }
  EXPECT_LE(worst, o.voxel_size / 2);
}

TEST(SemanticVolumeTest, ContradictingViewsResolveByTheBayesianRule) {
  // A plane at z = 1 m facing the camera, seen three times from the same place.
  const geometry::Pinhole camera{60, 60, 31.5, 23.5, 64, 48};
  const cv::Mat depth(48, 64, CV_32F, cv::Scalar(1.0));
  const int K = 13, P = 64 * 48;
  auto constant = [&](int label, float p) {
    std::vector<float> out(size_t(K * P), (1 - p) / (K - 1));
    std::fill(out.begin() + (label - 1) * P, out.begin() + label * P, p);
    return out;
  };
  const auto says_bed = constant(1, 0.7f), says_books = constant(2, 0.6f);
  map::VolumeOptions o;
  map::SemanticVolume volume(o, K);
  const geometry::Pose T = geometry::Pose::Identity();
  volume.integrate({depth, camera, T, says_bed.data(), 48, 64}, "bed");
  volume.integrate({depth, camera, T, says_books.data(), 48, 64}, "books");

  // Posterior ∝ 0.7 * 0.4/12 (bed), 0.3/12 * 0.6 (books), 0.3/12 * 0.4/12 (each other).
  const double bed = 0.7 * 0.4 / 12, books = 0.3 / 12 * 0.6, other = 0.3 / 12 * 0.4 / 12;
  const double z = bed + books + 11 * other;
  const auto post = volume.posterior(volume.voxel_of({0.0, 0.0, 1.005}));
  ASSERT_EQ(post.observations, 2);
  // Within the 16-bit log-probabilities' bound for two views (quantised_log.h).
  const double tol = 2 * 2 * map::QuantisedLog::kErrorPerView;
  EXPECT_NEAR(post.log_probability[0], std::log(bed / z), tol);
  EXPECT_NEAR(post.log_probability[1], std::log(books / z), tol);
  EXPECT_NEAR(post.log_probability[5], std::log(other / z), tol);
  auto mesh = volume.extract_mesh();
  ASSERT_GT(mesh.positions.size(), 100u);
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    EXPECT_NEAR(mesh.positions[i].z(), 1.0, 1e-4);
    ASSERT_EQ(mesh.labels[i], 1) << i;
    ASSERT_NEAR(mesh.confidence[i], bed / z, tol) << i;
  }
  // One more view for books turns it: 0.7 (0.4/12)^2 against 0.3/12 0.6^2.
  volume.integrate({depth, camera, T, says_books.data(), 48, 64}, "books again");
  mesh = volume.extract_mesh();
  const double bed3 = bed * 0.4 / 12, books3 = books * 0.6, other3 = other * 0.4 / 12;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    ASSERT_EQ(mesh.labels[i], 2) << i;
    ASSERT_NEAR(mesh.confidence[i], books3 / (bed3 + books3 + 11 * other3), 1.5 * tol) << i;
  }
  // The surface faces the camera: every triangle winds counter-clockwise seen from it.
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f n =
        (mesh.positions[size_t(t[1])] - mesh.positions[size_t(t[0])])
            .cross(mesh.positions[size_t(t[2])] - mesh.positions[size_t(t[0])]);
    ASSERT_LT(n.z(), 0);
  }

  // Bad input names the view.
  EXPECT_THROW(volume.integrate({cv::Mat(10, 10, CV_32F), camera, T, says_bed.data(), 48, 64}, "v"),
               std::invalid_argument);
  auto bad = says_bed;
  bad[7] = std::nanf("");
  try {
    volume.integrate({depth, camera, T, bad.data(), 48, 64}, "the nan view");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the nan view"), std::string::npos);
  }
}

// --label-mesh's rule on any points: a point with an observed neighbour voxel as the
// map's own vertices; else the nearest observed voxel centre within the distance; else 0.
TEST(SemanticVolumeTest, AnyMeshIsLabelledByItsNeighboursOrTheNearestObservedVoxel) {
  const geometry::Pinhole camera{60, 60, 31.5, 23.5, 64, 48};
  const cv::Mat depth(48, 64, CV_32F, cv::Scalar(1.0));
  const int K = 13, P = 64 * 48;
  std::vector<float> says_bed(size_t(K * P), 0.3f / 12);
  std::fill(says_bed.begin(), says_bed.begin() + P, 0.7f);
  map::VolumeOptions o;  // 2 cm voxels, labels within 8 cm of the measured depth
  map::SemanticVolume volume(o, K);
  volume.integrate({depth, camera, geometry::Pose::Identity(), says_bed.data(), 48, 64}, "bed");
  io::LabelledMesh points;
  // On the plane; 11 cm behind the camera's measurement (the voxels there unobserved, the
  // nearest observed centre at 1.07 m, 4 cm away); a metre away.
  points.positions = {{0.f, 0.f, 1.f}, {0.f, 0.f, 1.11f}, {0.f, 0.f, 2.f}};
  auto near = points;
  const auto posterior = volume.label_any_mesh(near, 0.05);
  ASSERT_EQ(posterior.size(), size_t(3 * K));
  EXPECT_EQ(near.labels, (std::vector<int32_t>{1, 1, 0}));
  // One view: its probabilities, within the 16-bit log-probabilities' bound.
  const double tol = 2 * map::QuantisedLog::kErrorPerView;
  EXPECT_NEAR(posterior[0], 0.7, tol * 0.7);
  EXPECT_NEAR(posterior[1], 0.3 / 12, tol * 0.3 / 12);
  EXPECT_NEAR(posterior[size_t(K)], 0.7, tol * 0.7);  // the nearest voxel's
  EXPECT_NEAR(near.confidence[1], 0.7, tol * 0.7);
  for (int k = 0; k < K; ++k) EXPECT_EQ(posterior[size_t(2 * K + k)], 0.f);
  auto strict = points;  // 3 cm: the second point has no observed voxel that close
  volume.label_any_mesh(strict, 0.03);
  EXPECT_EQ(strict.labels, (std::vector<int32_t>{1, 0, 0}));
  // The map's own vertices keep their labels.
  auto mesh = volume.extract_mesh();
  auto again = mesh;
  volume.label_any_mesh(again, 0.05);
  EXPECT_EQ(again.labels, mesh.labels);
}

TEST(SemanticVolumeTest, TheLabelLatticeIsOpen3DsVoxelLattice) {
  // Open3D's own voxels (a ScalableTSDFVolume of the same settings) have their centres at
  // (i + 0.5) * voxel_size, where the label voxels' are.
  map::VolumeOptions o;
  o.voxel_size = 0.03;
  open3d::pipelines::integration::ScalableTSDFVolume tsdf(
      o.voxel_size, o.truncation, open3d::pipelines::integration::TSDFVolumeColorType::NoColor);
  open3d::geometry::Image depth, color;
  depth.Prepare(64, 48, 1, 4);
  color.Prepare(64, 48, 1, 4);
  for (int i = 0; i < 64 * 48; ++i) reinterpret_cast<float*>(depth.data_.data())[i] = 1.3f;
  tsdf.Integrate(open3d::geometry::RGBDImage(color, depth),
                 open3d::camera::PinholeCameraIntrinsic(64, 48, 60, 60, 31.5, 23.5),
                 Eigen::Matrix4d::Identity());
  const auto centres = tsdf.ExtractVoxelPointCloud();
  ASSERT_GT(centres->points_.size(), 100u);
  map::SemanticVolume volume(o, 13);
  for (const auto& c : centres->points_) {
    const Eigen::Vector3d f = c / o.voxel_size - Eigen::Vector3d::Constant(0.5);
    ASSERT_NEAR((f - f.array().round().matrix()).norm(), 0, 1e-6) << c.transpose();
    // ... and voxel_of names the voxel with that centre.
    ASSERT_EQ(volume.voxel_of(c), f.array().round().cast<int>().matrix());
  }
}

TEST(SynthMeshTest, RenderedDepthLiesOnTheSceneMeshWithItsLabels) {
  const auto scene = data::synth::generate_scene(11);
  const auto mesh = data::synth::scene_mesh(scene);
  ASSERT_EQ(mesh.triangles.size(), 12 * (1 + scene.boxes.size()));
  const data::synth::RayCaster caster(scene);
  const auto camera = data::synth::synthetic_camera(40, 30);
  const auto T = look_at(Eigen::Vector3d(0.5, 0.5, 1.5), scene.room_size / 2);
  const auto frame = data::synth::render(scene, caster, T, camera, {}, 1);
  int agree = 0;
  for (int v = 0; v < 30; ++v)
    for (int u = 0; u < 40; ++u) {
      const double d = frame.depth_true.at<float>(v, u);
      const Eigen::Vector3d p =
          T * Eigen::Vector3d((u - camera.cx) / camera.fx * d, (v - camera.cy) / camera.fy * d, d);
      const auto [dist, label] = nearest_face(mesh, p);
      EXPECT_LT(dist, 1e-4);
      agree += label == frame.labels.at<uint8_t>(v, u);
    }
  EXPECT_GE(agree, 40 * 30 * 97 / 100);  // pixels on an edge may take either face's label
}

// mvcnet-map's job on a synthetic world of two rooms with probabilities made from the
// true labels (fused: 0.9 on the true class; single: uniform).
class BuildMapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto w = test::world_options(2, 12, 80, 60, 21);
    w.keyframe_every = 4;
    w.radius = 2;
    world_ = test::synthetic_world("map_job", w);
    dir_ = fs::temp_directory_path() / ("mvcnet_map_out_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "fused/probabilities/single");
    for (const auto& f : data::SequenceDataset::find_sequence_files({world_.string()})) {
      const auto s = io::read_sequence(f);
      const cv::Mat labels = io::read_labels(s.path(s.keyframe_labels));
      const auto p = confident_probabilities(labels, 13, 0.9f);
      const auto name = io::sequence_name(f);
      io::write_npy((dir_ / "fused/probabilities" / (name + ".npy")).string(),
                    torch::from_blob(const_cast<float*>(p.data()), {13, labels.rows, labels.cols}));
      io::write_npy((dir_ / "fused/probabilities/single" / (name + ".npy")).string(),
                    torch::full({13, labels.rows, labels.cols}, 1.0 / 13));
    }
  }
  void TearDown() override { fs::remove_all(dir_); }
  map::BuildMapOptions options(const std::string& out) const {
    map::BuildMapOptions o;
    o.fused = (dir_ / "fused").string();
    o.sequences = {world_.string()};
    o.scene = "scene_000";
    o.out = (dir_ / out).string();
    o.evaluate = true;
    o.progress = false;
    return o;
  }
  std::string error_of(const map::BuildMapOptions& o) const {
    try {
      map::build_map(o);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "(no error)";
  }
  fs::path world_, dir_;
};

TEST_F(BuildMapTest, WritesAMapOpen3DOpensWithScores) {
  const auto o = options("map");
  const auto s = map::build_map(o);
  EXPECT_EQ(s.scene, "scene_000");
  EXPECT_EQ(s.keyframes, 3);
  open3d::geometry::TriangleMesh mesh;
  ASSERT_TRUE(open3d::io::ReadTriangleMesh(o.out + "/map.ply", mesh));
  EXPECT_EQ(int64_t(mesh.vertices_.size()), s.vertices);
  EXPECT_EQ(int64_t(mesh.triangles_.size()), s.triangles);
  EXPECT_TRUE(mesh.HasVertexColors());
  open3d::geometry::PointCloud cloud;
  ASSERT_TRUE(open3d::io::ReadPointCloud(o.out + "/points.ply", cloud));
  EXPECT_GT(cloud.points_.size(), 1000u);
  const auto ours = io::read_ply(o.out + "/map.ply");
  ASSERT_EQ(ours.labels.size(), mesh.vertices_.size());
  const cv::Mat picture = io::read_color(o.out + "/map.png");
  ASSERT_FALSE(picture.empty());
  EXPECT_EQ(picture.cols, 2 * o.map.render.width);
  // Probabilities from the true labels and the true poses: a near-perfect map (the
  // sensor's depth noise and holes remain).
  ASSERT_TRUE(s.evaluated_views && s.evaluated_surface);
  EXPECT_GT(s.view_accuracy, 0.95);
  EXPECT_LT(s.mean_distance, o.map.volume.voxel_size);  // 80x60 pixels, sensor noise
  EXPECT_GT(s.completeness, 0.9);
  EXPECT_GT(s.surface_accuracy, 0.9);
  const auto json = YAML::LoadFile(o.out + "/summary.json");  // JSON is YAML
  EXPECT_EQ(json["keyframes"].as<int>(), 3);
  EXPECT_NEAR(json["evaluation"]["against_surface"]["alignment"]["translation_m"].as<double>(), 0,
              1e-5);
  EXPECT_GT(json["volume"]["bytes"].as<double>(), 0);
  EXPECT_GT(json["class_areas_m2"]["wall"].as<double>(), 0.1);

  // The single-view probabilities (uniform here) give a map of equal confidence 1/13.
  auto single = options("single");
  single.map.source = "single";
  single.evaluate = false;
  map::build_map(single);
  const auto flat = io::read_ply(single.out + "/map.ply");
  ASSERT_EQ(flat.confidence.size(), flat.positions.size());
  for (size_t i = 0; i < flat.confidence.size(); i += 97)
    ASSERT_NEAR(flat.confidence[i], 1.0 / 13, 1e-4);
}

// --label-mesh: one label per vertex of any mesh in its order, the probabilities beside
// them. The map's own mesh, given back, gets exactly its own labels (a score of 1 by the
// benchmark's rules). (The synthetic world's true mesh is too coarse to score this way:
// its vertices are the rooms' corners.)
TEST_F(BuildMapTest, LabelMeshWritesTheBenchmarksFilesForAnyMesh) {
  const auto first = options("first");
  map::build_map(first);
  auto o = options("labelled");
  o.label_mesh = first.out + "/map.ply";
  map::build_map(o);
  const auto own = io::read_ply(o.label_mesh);
  const auto labels = eval::read_vertex_labels(o.out + "/vertex_labels/scene_000.txt");
  ASSERT_EQ(labels.size(), own.positions.size());
  // A vertex the map labels keeps its label; one it leaves unlabelled (no observed
  // neighbour voxel) takes the nearest observed voxel's within 5 cm.
  int64_t differ = 0, unlabelled = 0, filled = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (own.labels[i] > 0) {
      differ += labels[i] != own.labels[i];
    } else {
      ++unlabelled;
      filled += labels[i] > 0;
    }
  }
  EXPECT_EQ(differ, 0) << "of " << labels.size() - unlabelled << " labelled vertices";
  // The map's TSDF and labels share their blocks, so its own vertices all have an
  // observed neighbour; where one has none, the nearest voxel's label fills it.
  if (unlabelled > 0) EXPECT_GT(filled, 0) << "of " << unlabelled << " the map leaves unlabelled";
  const auto p = io::read_npy_floats(o.out + "/vertex_probabilities/scene_000.npy");
  EXPECT_EQ(p.shape, (std::vector<int64_t>{int64_t(own.positions.size()), 13}));
  for (size_t i = 0; i < labels.size(); i += 7) {
    if (labels[i] == 0) continue;
    const float* row = p.values.data() + i * 13;
    // The label's class has the largest posterior (ties, e.g. uniform ones, either way).
    ASSERT_GE(row[labels[i] - 1], *std::max_element(row, row + 13) - 1e-6f) << i;
    if (own.labels[i] > 0) {
      ASSERT_NEAR(row[labels[i] - 1], own.confidence[i], 1e-5) << i;
    }
  }
  // By the benchmark's rules against the map's own labels (its unlabelled vertices void).
  eval::ConfusionMatrix m(13);
  eval::add_vertex_labels(m, labels, std::vector<int64_t>(own.labels.begin(), own.labels.end()),
                          "scene_000");
  EXPECT_DOUBLE_EQ(m.scores().mean_iou, 1.0);
}

TEST_F(BuildMapTest, AMapInAnotherFrameIsAlignedByItsFirstKeyframe) {
  // Sequence files whose world frame is moved by G (as a tracker's frame would be): the
  // surface scores are those of the true frame, the alignment is G^-1.
  geometry::Pose G = geometry::Pose::Identity();
  G.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1).normalized()).toRotationMatrix();
  G.translation() = Eigen::Vector3d(1.5, -2.0, 0.3);
  const fs::path moved = dir_ / "moved/scene_000/sequences";
  fs::create_directories(moved);
  for (const auto& f :
       data::SequenceDataset::find_sequence_files({(world_ / "scene_000").string()})) {
    auto s = io::read_sequence(f);
    s.T_world_key = (G * geometry::Pose(*s.T_world_key)).matrix();
    s.dataset = fs::relative(s.dataset_dir, moved).string();
    io::write_sequence((moved / fs::path(f).filename()).string(), s);
  }
  auto o = options("moved_map");
  o.sequences = {(dir_ / "moved").string()};
  o.scene = "";  // one scene: none needed
  const auto s = map::build_map(o);
  const auto ref = map::build_map(options("true_map"));
  EXPECT_NEAR(s.mean_distance, ref.mean_distance, 2e-3);
  EXPECT_NEAR(s.completeness, ref.completeness, 0.03);
  EXPECT_NEAR(s.view_accuracy, ref.view_accuracy, 0.02);
  const auto json = YAML::LoadFile(o.out + "/summary.json");
  const auto T_true_map = json["evaluation"]["against_surface"]["alignment"]["T_true_map"];
  const Eigen::Matrix4d expected = G.inverse().matrix();
  for (int i = 0; i < 16; ++i)
    EXPECT_NEAR(T_true_map[i].as<double>(), expected(i / 4, i % 4), 1e-5) << i;
}

TEST_F(BuildMapTest, BadInputGivesErrorsNamingTheFileOrOption) {
  auto o = options("bad");
  o.scene = "";
  EXPECT_NE(error_of(o).find("name one with --scene"), std::string::npos) << error_of(o);
  o.scene = "scene_009";
  EXPECT_NE(error_of(o).find("--scene scene_009"), std::string::npos) << error_of(o);
  // A missing probabilities file is named, with the flag that writes it.
  o = options("bad");
  const auto files = data::SequenceDataset::find_sequence_files({(world_ / "scene_000").string()});
  const auto npy = dir_ / "fused/probabilities" / (io::sequence_name(files[1]) + ".npy");
  fs::rename(npy, dir_ / "aside.npy");
  std::string e = error_of(o);
  EXPECT_NE(e.find(npy.string()), std::string::npos) << e;
  EXPECT_NE(e.find("--probabilities"), std::string::npos) << e;
  // Probabilities of the wrong shape: 2-D, channel-last, another aspect ratio, other
  // classes than the first keyframe's, more than 255 classes, NaN, not summing to 1.
  const auto good = io::read_npy_floats((dir_ / "aside.npy").string());
  const auto g = torch::from_blob(const_cast<float*>(good.values.data()), good.shape).clone();
  auto with_nan = g.clone();
  with_nan[0][0][0] = NAN;
  for (const auto& [bad, what] : std::vector<std::pair<torch::Tensor, std::string>>{
           {torch::ones({13, 5}), "[K, H, W]"},
           {g.permute({1, 2, 0}).contiguous(), "expected [K, H, W]"},
           {torch::full({13, 60, 60}, 1.0 / 13), "do not match the camera"},
           {torch::full({12, 60, 80}, 1.0 / 12), "12 classes, the first keyframe had 13"},
           {torch::full({256, 3, 4}, 1.0 / 256), "at most 255"},
           {with_nan, "sum to"},
           {g * 0.5, "sum to"}}) {
    io::write_npy(npy.string(), bad);
    e = error_of(o);
    EXPECT_NE(e.find(npy.string()), std::string::npos) << e;
    EXPECT_NE(e.find(what), std::string::npos) << e;
  }
  fs::rename(dir_ / "aside.npy", npy);
  // A version 1 sequence file has no world pose: named.
  const fs::path v1 = dir_ / "v1/scene_000/sequences";
  fs::create_directories(v1);
  std::ifstream in(files[0]);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  text.replace(text.find("version: 2"), 10, "version: 1");
  const size_t at = text.find("  T_world_key:");
  text.erase(at, text.find('\n', at) - at + 1);
  const size_t ds = text.find("dataset: ..");
  text.replace(ds, 11, "dataset: " + (world_ / "scene_000").string());
  const auto v1_file = (v1 / fs::path(files[0]).filename()).string();
  std::ofstream(v1_file) << text;
  o.sequences = std::vector<std::string>{v1_file};
  o.scene = "";
  e = error_of(o);
  EXPECT_NE(e.find(v1_file), std::string::npos) << e;
}

// Issue 29: a 0.001 m voxel on 3 keyframes ran for minutes or ended in a bare
// std::bad_alloc. What the map will take is counted from the keyframes first, by the
// integration's own sampling (here against the built volume's own statistics, at
// two voxel sizes), and a map above the bound is refused naming the estimate, the
// bound and the key.
TEST_F(BuildMapTest, TheMemoryIsCountedBeforeIntegratingAndAMapAboveTheBoundIsRefused) {
  std::vector<map::DepthView> views;
  for (const auto& f :
       data::SequenceDataset::find_sequence_files({(world_ / "scene_000").string()})) {
    const auto q = io::read_sequence(f);
    views.push_back({io::read_depth(q.path(q.keyframe_depth), q.depth_scale), q.camera,
                     Eigen::Isometry3d(*q.T_world_key)});
  }
  for (const double voxel : {0.04, 0.02}) {
    auto o = options("estimate" + std::to_string(int(voxel * 100)));
    o.evaluate = false;
    o.map.volume.voxel_size = voxel;
    map::build_map(o);
    const auto json = YAML::LoadFile(o.out + "/summary.json");
    const auto e = map::estimate_map_memory(views, o.map.volume, 13);
    EXPECT_EQ(e.label_blocks, json["volume"]["label_blocks"].as<int64_t>()) << voxel;
    EXPECT_EQ(e.tsdf_units, json["volume"]["tsdf_units"].as<int64_t>()) << voxel;
    EXPECT_EQ(e.bytes, json["volume"]["bytes"].as<int64_t>()) << voxel;
    // Counting stops at the bound: a lower bound above it.
    const auto stopped = map::estimate_map_memory(views, o.map.volume, 13, e.bytes / 4);
    EXPECT_GT(stopped.bytes, e.bytes / 4);
    EXPECT_LE(stopped.bytes, e.bytes);
  }
  // Above the bound: refused before anything is integrated.
  auto o = options("refused");
  o.map.volume.voxel_size = 0.001;
  o.map.max_memory_gb = 0.5;
  const auto message = error_of(o);
  EXPECT_NE(message.find("map.voxel_size=0.001"), std::string::npos) << message;
  EXPECT_NE(message.find("more than the 0.50 GB available (map.max_memory_gb)"), std::string::npos)
      << message;
  EXPECT_NE(message.find("or larger would fit"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(o.out + "/map.ply"));
  EXPECT_GT(map::available_memory_bytes(), 0);
}

// Issue 29: unclear or silent answers on inputs that do not belong together.
TEST_F(BuildMapTest, MismatchedInputsAreRefusedNamingTheFile) {
  const auto files = data::SequenceDataset::find_sequence_files({(world_ / "scene_000").string()});
  // A probabilities "file" that is a folder.
  auto o = options("folder");
  const auto npy = dir_ / "fused/probabilities" / (io::sequence_name(files[1]) + ".npy");
  fs::rename(npy, dir_ / "aside.npy");
  fs::create_directories(npy);
  auto e = error_of(o);
  EXPECT_NE(e.find(npy.string() + ": is not a file"), std::string::npos) << e;
  fs::remove(npy);
  fs::rename(dir_ / "aside.npy", npy);
  // A map of another class count than the true mesh's 13 classes.
  const fs::path other = dir_ / "fused20/probabilities";
  fs::create_directories(other);
  for (const auto& f : files) {
    const auto q = io::read_sequence(f);
    io::write_npy((other / (io::sequence_name(f) + ".npy")).string(),
                  torch::full({20, q.camera.height, q.camera.width}, 1.0 / 20));
  }
  o = options("classes");
  o.fused = (dir_ / "fused20").string();
  e = error_of(o);
  EXPECT_NE(e.find("the map has 20 classes"), std::string::npos) << e;
  EXPECT_NE(e.find("mesh.ply is labelled with mvcnet-synth's 13"), std::string::npos) << e;
  // A camera 1e7 m away (it was blamed on the probabilities), and a keyframe listed twice.
  const fs::path far = dir_ / "far/scene_000/sequences";
  fs::create_directories(far);
  for (const auto& f : files) {
    auto q = io::read_sequence(f);
    if (f == files[1]) (*q.T_world_key)(0, 3) = 1e7;
    q.dataset = fs::relative(q.dataset_dir, far).string();
    io::write_sequence((far / fs::path(f).filename()).string(), q);
  }
  o = options("far");
  o.sequences = {(dir_ / "far").string()};
  e = error_of(o);
  EXPECT_NE(e.find(fs::path(files[1]).filename().string() +
                   ": field 'keyframe.T_world_key' puts the camera 10000000"),
            std::string::npos)
      << e;
  fs::copy_file(world_ / "scene_000/sequences" / fs::path(files[0]).filename(),
                far / "copied.yaml");
  fs::copy_file(files[1], far / fs::path(files[1]).filename(),
                fs::copy_options::overwrite_existing);
  {
    auto q = io::read_sequence(files[1]);
    q.dataset = fs::relative(q.dataset_dir, far).string();
    io::write_sequence((far / fs::path(files[1]).filename()).string(), q);
    auto c = io::read_sequence(files[0]);
    c.dataset = fs::relative(c.dataset_dir, far).string();
    io::write_sequence((far / "copied.yaml").string(), c);
  }
  e = error_of(o);
  EXPECT_NE(e.find("copied.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("each keyframe is integrated once"), std::string::npos) << e;
}

TEST(MapConfigTest, ConfigsMapYamlDocumentsEveryDefaultAndBadValuesNameTheFile) {
  const std::string file = std::string(MVCNET_SOURCE_DIR) + "/configs/map.yaml";
  auto c = config::Config::load(file);
  map::read_map_options(c.root());
  EXPECT_NO_THROW(c.check_all_read());
  test::expect_documents_defaults(YAML::LoadFile(file), c, file);
  auto bad = config::Config::load(file);
  bad.set("map.truncation=0.001");
  try {
    map::read_map_options(bad.root());
    ADD_FAILURE();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("map.truncation"), std::string::npos) << e.what();
  }
  auto typo = config::Config::load(file);
  typo.set("map.voxel=0.01");
  map::read_map_options(typo.root());
  EXPECT_THROW(typo.check_all_read(), config::ConfigError);
}

// --save-map / --resume: a map continued from its file, with the keyframes it lacks,
// is the map one run builds, byte for byte (map file and mesh).
TEST_F(BuildMapTest, AResumedMapEqualsOneRunByteForByte) {
  std::vector<std::string> files;
  for (const auto& f : data::SequenceDataset::find_sequence_files({world_.string()}))
    if (f.find("scene_000") != std::string::npos) files.push_back(f);
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 3u);
  auto read = [](const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  };
  auto whole = options("whole");
  whole.save_volume = true;
  map::build_map(whole);
  auto first = options("first");
  first.save_volume = true;
  first.sequences = {files[0], files[1]};
  EXPECT_EQ(map::build_map(first).keyframes, 2);
  auto rest = options("rest");
  rest.save_volume = true;
  rest.resume = first.out + "/volume.mvcmap";
  const auto s = map::build_map(rest);
  EXPECT_EQ(s.keyframes, 3);
  EXPECT_EQ(s.resumed_keyframes, 2);
  const std::string a = read(whole.out + "/volume.mvcmap"), b = read(rest.out + "/volume.mvcmap");
  ASSERT_GT(a.size(), 10000u);
  EXPECT_TRUE(a == b);
  EXPECT_TRUE(read(whole.out + "/map.ply") == read(rest.out + "/map.ply"));
  EXPECT_FALSE(read(first.out + "/map.ply") == read(rest.out + "/map.ply"));

  // Another voxel size than the map's, another geometry rule, several scenes: refused,
  // naming the file and the key.
  auto other = options("other");
  other.resume = rest.resume;
  other.map.volume.voxel_size = 0.03;
  EXPECT_NE(error_of(other).find("map.voxel_size"), std::string::npos) << error_of(other);
  other = options("other");
  other.resume = rest.resume;
  other.map.geometry = "all_frames";
  EXPECT_NE(error_of(other).find("map.geometry keyframes"), std::string::npos);
  // A damaged map file names itself.
  const std::string cut = (dir_ / "cut.mvcmap").string();
  std::ofstream(cut, std::ios::binary) << a.substr(0, a.size() / 2);
  other = options("other");
  other.resume = cut;
  EXPECT_NE(error_of(other).find(cut), std::string::npos) << error_of(other);
}

}  // namespace
}  // namespace mvcnet
