// Issue 31: every room in one table by the ScanNet 3D benchmark's rules, and geometry from
// every frame. Checked against independent computations: the dense true mesh against
// the coarse one it subdivides and the frames' label images; the keyframe vote and the
// argmax on hand-computed views; the benchmark's counts summed over scenes by hand, and
// mvcnet-eval's scorer on the files the map wrote giving exactly the map's numbers;
// map.geometry all_frames against the frames of the sequence files counted by hand.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <tuple>

#include "../common/synthetic_world.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/data/synth/scene.h"
#include "mvcnet/data/synth/scene_mesh.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/eval/vertex_labels.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/npy.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/map/build_map.h"
#include "mvcnet/map/map_scores.h"
#include "mvcnet/map/semantic_volume.h"

namespace mvcnet {
namespace {
namespace fs = std::filesystem;

double point_triangle_distance(const Eigen::Vector3f& p, const io::LabelledMesh& m,
                               const Eigen::Vector3i& t) {
  const Eigen::Vector3d q = p.cast<double>();
  return (map::closest_point_on_triangle(q, m.positions[size_t(t[0])].cast<double>(),
                                         m.positions[size_t(t[1])].cast<double>(),
                                         m.positions[size_t(t[2])].cast<double>()) -
          q)
      .norm();
}

Eigen::Vector3d face_normal(const io::LabelledMesh& m, const Eigen::Vector3i& t) {
  const Eigen::Vector3d a = m.positions[size_t(t[0])].cast<double>(),
                        b = m.positions[size_t(t[1])].cast<double>(),
                        c = m.positions[size_t(t[2])].cast<double>();
  return (b - a).cross(c - a);
}

double mesh_area(const io::LabelledMesh& m) {
  double area = 0;
  for (const auto& t : m.triangles) area += 0.5 * face_normal(m, t).norm();
  return area;
}

TEST(DenseMeshTest, AUnitSquareIsCutAsTheRuleSays) {
  // A 1 m square (two triangles sharing a diagonal of 1.414 m) at 0.5 m: n = ceil(1.414 /
  // 0.5) = 3 per triangle, (n + 1)(n + 2) / 2 = 10 vertices each, the diagonal's 4
  // shared: 16 vertices, 2 n^2 = 18 triangles, legs 1/3 m, diagonals 0.471 m.
  io::LabelledMesh square;
  square.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  square.normals.assign(4, Eigen::Vector3f(0, 0, 1));
  square.labels.assign(4, data::synth::kFloor);
  square.triangles = {{0, 1, 2}, {0, 2, 3}};
  const auto dense = data::synth::subdivide_mesh(square, 0.5);
  EXPECT_EQ(dense.positions.size(), 16u);
  EXPECT_EQ(dense.triangles.size(), 18u);
  double longest = 0;
  for (const auto& t : dense.triangles)
    for (int k = 0; k < 3; ++k)
      longest = std::max(
          longest,
          double((dense.positions[size_t(t[k])] - dense.positions[size_t(t[(k + 1) % 3])]).norm()));
  EXPECT_NEAR(longest, std::sqrt(2.0) / 3, 1e-6);
  EXPECT_NEAR(mesh_area(dense), 1.0, 1e-6);
  // A vertex where two labels meet is one vertex per label.
  square.labels = {data::synth::kFloor, data::synth::kFloor, data::synth::kFloor,
                   data::synth::kFloor};
  io::LabelledMesh two = square;
  two.labels[3] = data::synth::kWall;      // the second triangle's first vertex is 0: floor
  two.triangles = {{0, 1, 2}, {3, 0, 2}};  // now labelled wall, sharing the diagonal
  const auto split = data::synth::subdivide_mesh(two, 0.5);
  EXPECT_EQ(split.positions.size(), 20u);  // the diagonal's 4 points twice
  EXPECT_THROW(data::synth::subdivide_mesh(square, 0), std::invalid_argument);
}

// Every dense vertex lies on a coarse triangle of its label and normal, every edge is at
// most the spacing, the area is the coarse mesh's, and every triangle faces as its
// coarse triangle does.
TEST(DenseMeshTest, VerticesLieOnTheCoarseTrianglesWithTheirLabelsAndEdgesWithinTheSpacing) {
  const auto scene = data::synth::generate_scene(7);
  const auto coarse = data::synth::scene_mesh(scene);
  for (const double spacing : {0.3, data::synth::kDenseMeshSpacing}) {
    const auto dense = data::synth::subdivide_mesh(coarse, spacing);
    ASSERT_EQ(dense.labels.size(), dense.positions.size());
    ASSERT_EQ(dense.normals.size(), dense.positions.size());
    EXPECT_NEAR(mesh_area(dense), mesh_area(coarse), 1e-4 * mesh_area(coarse)) << spacing;
    for (const auto& t : dense.triangles)
      for (int k = 0; k < 3; ++k)
        ASSERT_LE((dense.positions[size_t(t[k])] - dense.positions[size_t(t[(k + 1) % 3])]).norm(),
                  spacing + 1e-5)
            << spacing;
    if (spacing < 0.1) continue;  // the on-triangle search is brute force: the coarse spacing
    EXPECT_GT(dense.positions.size(), 4 * coarse.positions.size());
    for (size_t i = 0; i < dense.positions.size(); ++i) {
      bool on = false;
      for (const auto& t : coarse.triangles)
        if (coarse.labels[size_t(t[0])] == dense.labels[i] &&
            (coarse.normals[size_t(t[0])] - dense.normals[i]).norm() < 1e-6 &&
            point_triangle_distance(dense.positions[i], coarse, t) < 1e-5) {
          on = true;
          break;
        }
      ASSERT_TRUE(on) << "vertex " << i << " lies on no coarse triangle of label "
                      << dense.labels[i];
    }
    for (const auto& t : dense.triangles) {
      // The coarse triangle of its label and normal holding its centre faces the same way
      // (two boxes of one label may touch back to back).
      const Eigen::Vector3f c = (dense.positions[size_t(t[0])] + dense.positions[size_t(t[1])] +
                                 dense.positions[size_t(t[2])]) /
                                3;
      const Eigen::Vector3d n = face_normal(dense, t);
      if (n.norm() == 0) continue;
      for (const auto& ct : coarse.triangles)
        if (coarse.labels[size_t(ct[0])] == dense.labels[size_t(t[0])] &&
            (coarse.normals[size_t(ct[0])] - dense.normals[size_t(t[0])]).norm() < 1e-6 &&
            point_triangle_distance(c, coarse, ct) < 1e-5) {
          EXPECT_GT(n.dot(face_normal(coarse, ct)), 0);
          break;
        }
    }
  }
}

// mvcnet-synth writes mesh_dense.ply for the scenes --dense-mesh names: the part of the
// subdivided mesh the frames scan, each vertex one of the subdivision's with its label.
// Against the frames' own label images at the true poses: the kept vertices are nearly
// all seen with their label by a frame, the left-out ones nearly never.
TEST(DenseMeshTest, TheWorldsDenseMeshIsTheSurfaceTheFramesSee) {
  auto w = test::world_options(3, 12, 80, 60, 33);
  w.keyframe_every = 4;
  w.radius = 2;
  const auto& world = test::synthetic_world("dense_test_only", w);  // --dense-mesh test
  int dense_files = 0;
  for (int s = 0; s < 3; ++s)
    dense_files += fs::exists(world / ("scene_00" + std::to_string(s)) / "mesh_dense.ply");
  EXPECT_EQ(dense_files, 1);  // the one test scene
  const fs::path scene = world / "scene_002";
  ASSERT_TRUE(fs::exists(scene / "mesh_dense.ply"));
  const auto dense = io::read_ply((scene / "mesh_dense.ply").string());
  const auto full = data::synth::subdivide_mesh(io::read_ply((scene / "mesh.ply").string()),
                                                data::synth::kDenseMeshSpacing);
  std::map<std::tuple<float, float, float, int>, size_t> in_full;
  for (size_t i = 0; i < full.positions.size(); ++i)
    in_full.emplace(std::tuple{full.positions[i].x(), full.positions[i].y(), full.positions[i].z(),
                               full.labels[i]},
                    i);
  std::vector<uint8_t> kept(full.positions.size(), 0);
  for (size_t i = 0; i < dense.positions.size(); ++i) {
    const auto it = in_full.find(std::tuple{dense.positions[i].x(), dense.positions[i].y(),
                                            dense.positions[i].z(), dense.labels[i]});
    ASSERT_NE(it, in_full.end()) << "vertex " << i << " is none of the subdivision's";
    kept[it->second] = 1;
  }
  const auto d = data::read_tum_dataset(scene.string());
  const auto seq =
      io::read_sequence(data::SequenceDataset::find_sequence_files({scene.string()}).front());
  std::vector<cv::Mat> labels, depths;
  for (const auto& f : d.frames) {
    labels.push_back(io::read_labels((scene / "label" / fs::path(f.rgb).filename()).string()));
    depths.push_back(io::read_depth((scene / f.depth).string(), seq.depth_scale));
  }
  int64_t labelled = 0, labelled_seen = 0, left = 0, left_seen = 0;
  for (size_t i = 0; i < full.positions.size(); ++i) {
    if (full.labels[i] == 0) continue;  // void faces: nothing to tell
    bool seen = false;
    for (size_t f = 0; f < d.frames.size() && !seen; ++f) {
      const Eigen::Vector3d q =
          d.frames[f].T_world_cam->inverse() * full.positions[i].cast<double>();
      if (q.z() <= 0) continue;
      const long u = std::lround(seq.camera.fx * q.x() / q.z() + seq.camera.cx);
      const long v = std::lround(seq.camera.fy * q.y() / q.z() + seq.camera.cy);
      if (u < 0 || v < 0 || u >= labels[f].cols || v >= labels[f].rows) continue;
      const float z = depths[f].at<float>(int(v), int(u));
      seen = labels[f].at<uint8_t>(int(v), int(u)) == full.labels[i] &&
             (z == 0 || std::abs(z - q.z()) < 0.05);
    }
    if (kept[i]) {
      ++labelled;
      labelled_seen += seen;
    } else {
      ++left;
      left_seen += seen;
    }
  }
  ASSERT_GT(labelled, 1000);
  ASSERT_GT(left, 1000);
  EXPECT_GT(double(labelled_seen) / labelled, 0.9) << labelled_seen << " of " << labelled;
  EXPECT_LT(double(left_seen) / left, 0.02) << left_seen << " of " << left;
}

// A camera at the origin looking along +z at a wall 2 m away.
map::LabelledView wall_view(int left_label, int right_label) {
  map::LabelledView v;
  v.camera = {50, 50, 9.5, 7.5, 20, 16};
  v.depth = cv::Mat(16, 20, CV_32F, cv::Scalar(2.0f));
  v.labels = cv::Mat(16, 20, CV_8U, cv::Scalar(left_label));
  v.labels(cv::Rect(10, 0, 10, 16)).setTo(right_label);
  return v;
}

TEST(KeyframeVoteTest, HandComputedVotes) {
  // Points on the wall's left and right halves, one 1 m behind it (hidden), one behind
  // the camera, one outside the image.
  const std::vector<Eigen::Vector3f> points = {{-0.1f, 0, 2}, {0.1f, 0, 2}, {-0.1f, 0, 3},
                                               {0, 0, -2},    {5, 0, 2},    {-0.1f, 0, 2.04f}};
  const auto one = map::keyframe_vote_labels(points, {wall_view(3, 5)}, 13, 0.05);
  EXPECT_EQ(one, (std::vector<int64_t>{3, 5, 0, 0, 0, 3}));
  // A tie (3 against 5) goes to the lower class; two against one to the majority; void
  // and labels above the class count cast no vote.
  EXPECT_EQ(map::keyframe_vote_labels(points, {wall_view(5, 5), wall_view(3, 3)}, 13, 0.05)[0], 3);
  EXPECT_EQ(map::keyframe_vote_labels(points, {wall_view(5, 5), wall_view(3, 3), wall_view(5, 5)},
                                      13, 0.05)[0],
            5);
  EXPECT_EQ(map::keyframe_vote_labels(points, {wall_view(0, 0), wall_view(20, 20), wall_view(4, 4)},
                                      13, 0.05)[0],
            4);
  // A view with a missing depth there sees nothing.
  auto holed = wall_view(3, 3);
  holed.depth.setTo(0);
  EXPECT_EQ(map::keyframe_vote_labels(points, {holed}, 13, 0.05)[0], 0);
}

TEST(KeyframeVoteTest, ArgmaxLabelsTakeThePixelCoveringEachDepthPixelAndTiesGoLow) {
  // Probabilities of 3 classes at 2x2 for a 4x4 depth image.
  const std::vector<float> p = {// class 1
                                0.6f, 0.2f, 0.4f, 0.1f,
                                // class 2
                                0.3f, 0.2f, 0.4f, 0.1f,
                                // class 3
                                0.1f, 0.6f, 0.2f, 0.8f};
  const cv::Mat l = map::argmax_labels(p.data(), 3, 2, 2, 4, 4);
  ASSERT_EQ(l.rows, 4);
  ASSERT_EQ(l.cols, 4);
  const int expected[2][2] = {{1, 3}, {1, 3}};  // (1, 0): 0.4 = 0.4, the lower class
  for (int v = 0; v < 4; ++v)
    for (int u = 0; u < 4; ++u) EXPECT_EQ(l.at<uint8_t>(v, u), expected[v / 2][u / 2]) << v << u;
}

TEST(VertexBenchmarkTest, CountsAreSummedOverScenesBeforeIoU) {
  // Two scenes by the benchmark's rules (eval::add_vertex_labels), summed by
  // VertexBenchmark::add, against the IoUs computed by hand from the summed counts.
  map::VertexBenchmark a, b;
  for (auto* x : {&a, &b}) x->evaluated = true, x->classes = 3, x->scenes = 1;
  eval::ConfusionMatrix ma(3), mb(3);
  eval::add_vertex_labels(ma, {1, 1, 2, 0}, {1, 2, 2, 3}, "a");  // TP1, FN2/FP1, TP2, FN3
  eval::add_vertex_labels(mb, {1, 3, 2}, {1, 0, 1}, "b");        // TP1, void, FN1/FP2
  a.map_counts = a.vote_counts = ma.counts();
  b.map_counts = mb.counts();
  b.vote_counts = ma.counts();
  a.vertices = 4, b.vertices = 3, b.ignored = 1;
  map::VertexBenchmark sum;
  sum.add(a);
  sum.add(b);
  EXPECT_EQ(sum.scenes, 2);
  EXPECT_EQ(sum.vertices, 7);
  EXPECT_EQ(sum.ignored, 1);
  const auto s = sum.map().scores;
  // Class 1: TP 2, FP 1 (scene a's true 2), FN 1 (scene b's predicted 2): 2/4.
  // Class 2: TP 1, FP 1, FN 1: 1/3. Class 3: TP 0, FN 1, FP 0 (b's 3 is on a void vertex): 0.
  EXPECT_DOUBLE_EQ(*s.ious[0], 2.0 / 4);
  EXPECT_DOUBLE_EQ(*s.ious[1], 1.0 / 3);
  EXPECT_DOUBLE_EQ(*s.ious[2], 0.0);
  EXPECT_DOUBLE_EQ(s.mean_iou, (0.5 + 1.0 / 3 + 0) / 3);
  // Not the mean of the scenes' IoUs: scene a alone has class 1 at 1/2, scene b 1/2.
  const auto v = sum.vote().scores;  // scene a twice: its IoUs
  EXPECT_DOUBLE_EQ(v.mean_iou, ma.scores().mean_iou);
  map::VertexBenchmark other;
  other.evaluated = true, other.classes = 4;
  EXPECT_THROW(sum.add(other), std::runtime_error);
}

// Maps of every scene of a world with probabilities made from the true labels (0.9 on
// the true class), as in map_test's BuildMapTest.
class SplitMapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto w = test::world_options(3, 12, 80, 60, 41);
    w.keyframe_every = 4;
    w.radius = 2;
    w.dense_mesh = "all";
    world_ = test::synthetic_world("map_split", w);
    dir_ = fs::temp_directory_path() / ("mvcnet_map_split_out_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "fused/probabilities/single");
    for (const auto& f : data::SequenceDataset::find_sequence_files({world_.string()})) {
      const auto s = io::read_sequence(f);
      const cv::Mat labels = io::read_labels(s.path(s.keyframe_labels));
      const int64_t P = labels.total();
      std::vector<float> p(size_t(13 * P), 0.1f / 12);
      for (int64_t i = 0; i < P; ++i) {
        const int l = labels.data[i];
        if (l >= 1 && l <= 13)
          p[size_t((l - 1) * P + i)] = 0.9f;
        else
          for (int k = 0; k < 13; ++k) p[size_t(k * P + i)] = 1.0f / 13;
      }
      const auto name = io::sequence_name(f);
      io::write_npy((dir_ / "fused/probabilities" / (name + ".npy")).string(),
                    torch::from_blob(p.data(), {13, labels.rows, labels.cols}).clone());
      io::write_npy((dir_ / "fused/probabilities/single" / (name + ".npy")).string(),
                    torch::full({13, labels.rows, labels.cols}, 1.0 / 13));
    }
  }
  void TearDown() override { fs::remove_all(dir_); }
  map::BuildMapOptions options(const std::string& out) const {
    map::BuildMapOptions o;
    o.fused = (dir_ / "fused").string();
    o.sequences = {world_.string()};
    o.out = (dir_ / out).string();
    o.evaluate = true;
    o.progress = false;
    return o;
  }
  fs::path world_, dir_;
};

TEST_F(SplitMapTest, EveryScenesMapAndOneBenchmarkTableThatMvcnetEvalReproduces) {
  const auto o = options("all");
  const auto r = map::build_maps(o);
  ASSERT_TRUE(r.several);
  ASSERT_EQ(r.scenes.size(), 3u);
  const auto json = YAML::LoadFile(o.out + "/summary.json");
  EXPECT_EQ(json["scenes"].as<int>(), 3);
  const auto b = json["evaluation"]["benchmark"];
  // By hand: each scene's files under OUT/<scene>/ added up by the benchmark's rules.
  eval::ConfusionMatrix by_hand(13), vote_by_hand(13);
  int64_t vertices = 0;
  for (const auto& s : r.scenes) {
    const fs::path folder = fs::path(o.out) / s.scene;
    for (const char* f : {"map.ply", "summary.json", "scores.md", "benchmark.md"})
      EXPECT_TRUE(fs::exists(folder / f)) << folder / f;
    const auto truth_mesh = io::read_ply((world_ / s.scene / "mesh_dense.ply").string());
    const auto truth =
        eval::read_vertex_labels((folder / "vertex_labels_gt" / (s.scene + ".txt")).string());
    ASSERT_EQ(truth.size(), truth_mesh.labels.size());
    for (size_t i = 0; i < truth.size(); ++i) ASSERT_EQ(truth[i], truth_mesh.labels[i]) << i;
    eval::add_vertex_labels(
        by_hand, eval::read_vertex_labels((folder / "vertex_labels" / (s.scene + ".txt")).string()),
        truth, s.scene);
    eval::add_vertex_labels(
        vote_by_hand,
        eval::read_vertex_labels((folder / "vertex_labels_vote" / (s.scene + ".txt")).string()),
        truth, s.scene);
    vertices += int64_t(truth.size());
    // The scene's own summary names its own benchmark.
    const auto sj = YAML::LoadFile((folder / "summary.json").string());
    EXPECT_NEAR(sj["evaluation"]["benchmark"]["map"]["mean_iou"].as<double>(),
                s.benchmark.map().scores.mean_iou, 1e-9);
  }
  EXPECT_EQ(r.total.benchmark.map_counts, by_hand.counts());
  EXPECT_EQ(r.total.benchmark.vote_counts, vote_by_hand.counts());
  EXPECT_EQ(b["map"]["vertices"].as<int64_t>(), vertices);
  // mvcnet-eval --vertex-pred OUT/vertex_labels --vertex-gt OUT/vertex_labels_gt: exactly
  // the map's numbers (and the vote's from its folder); summary.json writes them with 10
  // significant digits, as mvcnet-eval's own summary does.
  for (const auto& [folder, key] :
       {std::pair{"vertex_labels", "map"}, {"vertex_labels_vote", "keyframe_vote"}}) {
    const auto e =
        eval::score_vertex_label_folders(o.out + "/" + folder, o.out + "/vertex_labels_gt", 13);
    const auto mine =
        std::string(key) == "map" ? r.total.benchmark.map() : r.total.benchmark.vote();
    EXPECT_EQ(e.scenes, 3);
    EXPECT_EQ(e.vertices, vertices);
    EXPECT_EQ(e.ignored, mine.ignored);
    EXPECT_EQ(e.scores.mean_iou, mine.scores.mean_iou) << key;
    EXPECT_EQ(e.scores.ious, mine.scores.ious) << key;
    EXPECT_NEAR(e.scores.mean_iou, b[key]["mean_iou"].as<double>(), 1e-9) << key;
    const auto names = json["evaluation"]["benchmark"][key]["iou"];
    int c = 0;
    for (const auto& it : names) {
      if (e.scores.ious[size_t(c)])
        EXPECT_NEAR(*e.scores.ious[size_t(c)], it.second.as<double>(), 1e-9) << key << " " << c;
      else
        EXPECT_TRUE(it.second.IsNull()) << key << " " << c;
      ++c;
    }
    EXPECT_EQ(c, 13);
  }
  // From the true labels' probabilities the map labels the scanned surface well, and
  // labels vertices the keyframes saw: most of the evaluated ones.
  const auto m = r.total.benchmark.map();
  EXPECT_GT(m.scores.mean_iou, 0.5);
  EXPECT_GT(double(r.total.benchmark.map_labelled) / (vertices - m.ignored), 0.5);
  // The tables: one row per scene and one across them; map and vote rows.
  std::ifstream scores(o.out + "/scores.md");
  std::string text((std::istreambuf_iterator<char>(scores)), {});
  EXPECT_NE(text.find("| all | fused | true | keyframes |"), std::string::npos) << text;
  std::ifstream bench(o.out + "/benchmark.md");
  std::string btext((std::istreambuf_iterator<char>(bench)), {});
  EXPECT_NE(btext.find("| 3 | fused | true | keyframes | map |"), std::string::npos) << btext;
  EXPECT_NE(btext.find("| keyframe vote |"), std::string::npos) << btext;
}

// map.geometry all_frames: the depth of every other frame of the sequence files (each
// once) goes into the TSDF, the labels stay the keyframes'.
TEST_F(SplitMapTest, AllFramesIntegratesEveryFramesDepthAndTheKeyframesLabels) {
  auto k = options("keyframes");
  k.scene = "scene_001";
  k.map.evaluate.scanned = true;
  auto a = k;
  a.out = (dir_ / "all_frames").string();
  a.map.geometry = "all_frames";
  const auto sk = map::build_map(k);
  const auto sa = map::build_map(a);
  // 12 frames, keyframes 2, 6 and 10 with 2 on either side: 0 1 3 4 | 4 5 7 8 | 8 9 11,
  // nine distinct other frames.
  EXPECT_EQ(sk.keyframes, 3);
  EXPECT_EQ(sk.depth_frames, 0);
  EXPECT_EQ(sa.depth_frames, 9);
  // The labels are the keyframes' alone: the same label voxels, the same benchmark counts.
  const auto jk = YAML::LoadFile(k.out + "/summary.json"),
             ja = YAML::LoadFile(a.out + "/summary.json");
  EXPECT_EQ(jk["volume"]["label_voxels_observed"].as<int64_t>(),
            ja["volume"]["label_voxels_observed"].as<int64_t>());
  EXPECT_EQ(sk.benchmark.map_counts, sa.benchmark.map_counts);
  EXPECT_GT(ja["volume"]["tsdf_units"].as<int64_t>(), jk["volume"]["tsdf_units"].as<int64_t>());
  // The TSDF units are those the sampling of all 12 frames touches (the memory estimate's
  // count), at the poses T_world_key T_key_frame.
  std::vector<map::MapView> all;
  std::set<std::string> seen;
  for (const auto& f :
       data::SequenceDataset::find_sequence_files({(world_ / "scene_001").string()})) {
    const auto s = io::read_sequence(f);
    const Eigen::Matrix4d T = *s.T_world_key;
    if (seen.insert(io::format_timestamp(s.keyframe_timestamp)).second)
      all.push_back({io::read_depth(s.path(s.keyframe_depth), s.depth_scale), s.camera,
                     Eigen::Isometry3d(T)});
    for (const auto& fr : s.frames)
      if (seen.insert(io::format_timestamp(fr.timestamp)).second)
        all.push_back({io::read_depth(s.path(fr.depth), s.depth_scale), s.camera,
                       Eigen::Isometry3d(T * fr.T_key_frame)});
  }
  EXPECT_EQ(all.size(), 12u);
  const auto predicted = map::SemanticVolume::predict_statistics(all, a.map.volume, 13);
  EXPECT_EQ(predicted.tsdf_units, ja["volume"]["tsdf_units"].as<int64_t>());
  // The memory counted before integrating (over all 12 frames) bounds what was built.
  EXPECT_LE(ja["volume"]["bytes"].as<int64_t>(), predicted.tsdf_bytes + predicted.label_bytes);
  // More views: the surface they scan is covered, and the noise averages out.
  ASSERT_TRUE(sk.evaluated_scanned && sa.evaluated_scanned);
  EXPECT_GE(sa.completeness_scanned, sk.completeness_scanned);
  EXPECT_LT(sa.mean_distance, sk.mean_distance);
  EXPECT_EQ(ja["depth_only_frames"].as<int>(), 9);
  EXPECT_EQ(ja["geometry"].as<std::string>(), "all_frames");
}

TEST_F(SplitMapTest, BadCombinationsAreRefusedNamingTheFlags) {
  auto error_of = [](const map::BuildMapOptions& o) -> std::string {
    try {
      map::build_maps(o);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "(no error)";
  };
  auto o = options("label_several");
  o.evaluate = false;
  o.label_mesh = (world_ / "scene_000/mesh.ply").string();
  auto e = error_of(o);
  EXPECT_NE(e.find("--label-mesh"), std::string::npos) << e;
  EXPECT_NE(e.find("--scene"), std::string::npos) << e;
  o.scene = "scene_000";
  o.evaluate = true;  // the true mesh's labels would go to the same file
  e = error_of(o);
  EXPECT_NE(e.find("--label-mesh"), std::string::npos) << e;
  EXPECT_NE(e.find("mesh_dense.ply"), std::string::npos) << e;
  // Bad map.geometry and evaluate.scanned name the key.
  for (const auto& bad : {"map.geometry=every", "evaluate.scanned=maybe"}) {
    auto c = config::Config::empty("--set");
    c.set(bad);
    try {
      map::read_map_options(c.root());
      ADD_FAILURE() << bad;
    } catch (const config::ConfigError& err) {
      const std::string key = std::string(bad).substr(0, std::string(bad).find('='));
      EXPECT_NE(std::string(err.what()).find(key), std::string::npos) << err.what();
    }
  }
}

}  // namespace
}  // namespace mvcnet
