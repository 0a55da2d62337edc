#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "../common/synthetic_world.h"
#include "mvcnet/data/synth/dataset_writer.h"
#include "mvcnet/data/synth/trajectory.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet_ops/ops.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>
#include <algorithm>

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;
using namespace mvcnet::data::synth;

torch::Tensor to_tensor(const cv::Mat& m) {  // single channel -> [H,W] copy
  cv::Mat c = m.isContinuous() ? m : m.clone();
  const auto dtype = m.depth() == CV_32F ? torch::kFloat : torch::kUInt8;
  return torch::from_blob(c.data, {m.rows, m.cols}, dtype).clone();
}

torch::Tensor intrinsics(const geometry::Pinhole& c) {
  return torch::tensor({c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0}, torch::kFloat)
      .view({1, 3, 3});
}

torch::Tensor pose_tensor(const geometry::Pose& T) {
  Eigen::Matrix4f m = T.matrix().cast<float>();
  return torch::from_blob(m.data(), {4, 4}, torch::kFloat)
      .t()
      .contiguous()
      .unsqueeze(0);  // Eigen is column-major
}

TEST(SynthWorld, LabelsWarpedWithTrueDepthAndPosesAgreeWithTheKeyframe) {
  const int W = 160, H = 120, frames = 90;
  const auto camera = synthetic_camera(W, H);
  SensorOptions clean;
  clean.depth_noise = clean.depth_holes = false;
  double agree = 0, total = 0;
  for (uint64_t seed : {3u, 4u}) {
    const Scene scene = generate_scene(seed);
    const RayCaster caster(scene);
    const auto poses = make_trajectory(scene, frames, 30, seed);
    const int key = 45;
    const auto kf = render(scene, caster, poses[key], camera, clean, 1);
    auto key_depth = to_tensor(kf.depth_true).view({1, 1, H, W});
    auto key_labels = to_tensor(kf.labels).to(torch::kLong);
    for (int j : {key - 15, key - 5, key - 2, key + 2, key + 5, key + 15}) {
      const auto fr = render(scene, caster, poses[j], camera, clean, 2);
      auto T_frame_key = pose_tensor(poses[j].inverse() * poses[key]);
      auto K = intrinsics(camera);
      auto [grid, valid] = ops::depth_warp_grid(key_depth, T_frame_key, K, K, H, W,
                                                to_tensor(fr.depth_true).view({1, 1, H, W}), 0.02);
      // Labels as one-hot maps: the warped class is the one with the largest weight.
      auto onehot = torch::one_hot(to_tensor(fr.labels).to(torch::kLong), 14)
                        .permute({2, 0, 1})
                        .unsqueeze(0)
                        .to(torch::kFloat);
      auto warped = ops::warp_bilinear(onehot, grid, valid).argmax(1)[0];
      auto v = valid[0];
      agree += (warped == key_labels).logical_and(v).sum().item<double>();
      total += v.sum().item<double>();
      EXPECT_GT(v.sum().item<double>(), 0.2 * H * W)
          << "frame " << j << " barely overlaps the keyframe";
    }
  }
  const double ratio = agree / total;
  std::printf("synthetic labels warped into their keyframes agree on %.2f%% of %0.f valid pixels\n",
              100 * ratio, total);
  EXPECT_GE(ratio, 0.97);
}

TEST(SynthWorld, ScenesHaveEveryClassAFewPercentVoidAndSensorArtefacts) {
  const auto camera = synthetic_camera(160, 120);
  std::vector<double> count(14, 0);
  double pixels = 0, missing = 0, far_err = 0, near_err = 0, far_n = 0, near_n = 0;
  for (uint64_t seed = 0; seed < 6; ++seed) {
    const Scene scene = generate_scene(seed);
    const RayCaster caster(scene);
    const auto poses = make_trajectory(scene, 120, 30, seed);
    for (int i = 0; i < 120; i += 20) {
      const auto f = render(scene, caster, poses[i], camera, SensorOptions{}, i);
      for (int v = 0; v < f.labels.rows; ++v)
        for (int u = 0; u < f.labels.cols; ++u) {
          count[f.labels.at<uint8_t>(v, u)] += 1;
          const float z = f.depth.at<float>(v, u), zt = f.depth_true.at<float>(v, u);
          missing += z == 0;
          if (z > 0 && zt < 1.5) near_err += (z - zt) * (z - zt), ++near_n;
          if (z > 0 && zt > 3.0) far_err += (z - zt) * (z - zt), ++far_n;
        }
      pixels += f.labels.total();
    }
  }
  for (int c = 1; c <= 13; ++c) EXPECT_GT(count[c], 0) << "class " << c << " never appears";
  const double void_share = count[0] / pixels, missing_share = missing / pixels;
  std::printf(
      "void %.2f%%, missing depth %.2f%%, depth error rms %.1f mm (< 1.5 m) / %.1f mm (> 3 m)\n",
      100 * void_share, 100 * missing_share, 1e3 * std::sqrt(near_err / near_n),
      1e3 * std::sqrt(far_err / far_n));
  EXPECT_GT(void_share, 0.01);
  EXPECT_LT(void_share, 0.08);
  EXPECT_GT(missing_share, 0.005);
  EXPECT_LT(missing_share, 0.25);
  EXPECT_GT(far_err / far_n, 4 * near_err / near_n);  // noise grows with the distance
}

TEST(SynthWorld, TrajectoriesAreHandHeldAndStayInsideTheRoom) {
  for (uint64_t seed = 0; seed < 4; ++seed) {
    const Scene scene = generate_scene(seed);
    const auto poses = make_trajectory(scene, 300, 30, seed);
    double dist = 0, angle = 0;
    for (size_t i = 1; i < poses.size(); ++i) {
      dist += (poses[i].translation() - poses[i - 1].translation()).norm();
      angle += Eigen::AngleAxisd(poses[i - 1].rotation().transpose() * poses[i].rotation()).angle();
      const auto p = poses[i].translation();
      EXPECT_TRUE(p.x() > 0.5 && p.y() > 0.5 && p.x() < scene.room_size.x() - 0.5 &&
                  p.y() < scene.room_size.y() - 0.5 && p.z() > 1.0 && p.z() < 1.9);
    }
    const double seconds = 299 / 30.0;
    const double speed = dist / seconds, rate = angle / seconds * 180 / M_PI;
    EXPECT_GT(speed, 0.05) << "seed " << seed;
    EXPECT_LT(speed, 0.6) << "seed " << seed;
    EXPECT_GT(rate, 5) << "seed " << seed;
    EXPECT_LT(rate, 60) << "seed " << seed;
  }
}

std::string read_all(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(SynthWorld, TheSameSeedWritesTheSameBytes) {
  const auto base = fs::temp_directory_path() / "mvcnet_synth_determinism";
  fs::remove_all(base);
  auto o = world_options(2, 12, 64, 48, /*seed=*/5);
  o.keyframe_every = 6;
  o.radius = 3;
  o.out = (base / "a").string();
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const auto summary = write_dataset(o);
  at::set_num_threads(2);
  o.out = (base / "b").string();
  write_dataset(o);
  o.seed = 6;
  o.out = (base / "c").string();
  write_dataset(o);
  at::set_num_threads(threads);
  EXPECT_EQ(summary.frames, 24);
  EXPECT_EQ(summary.sequences, 4);
  EXPECT_EQ(summary.train.size() + summary.test.size(), 2u);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(base / "a")) {
    if (!e.is_regular_file()) continue;
    const auto rel = fs::relative(e.path(), base / "a");
    EXPECT_EQ(read_all(e.path()), read_all(base / "b" / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 70);
  EXPECT_NE(read_all(base / "a/scene_000/groundtruth.txt"),
            read_all(base / "c/scene_000/groundtruth.txt"));
  // Whatever compiled it: the world of seed 5 is this one (its trajectory and its mesh,
  // as GCC 12 and clang built them alike, 2026-12-18). A call with two random draws among
  // its arguments made clang's worlds differ from GCC's: the order of a call's arguments
  // is unspecified.
  EXPECT_EQ(io::fnv1a64_hex(read_all(base / "a/scene_000/groundtruth.txt") +
                            read_all(base / "a/scene_000/mesh.ply")),
            "ca900ec87611af84");
  // The sequence files it wrote read back and point at existing images of the right size.
  const auto seq_dir = base / "a/scene_000/sequences";
  for (const auto& e : fs::directory_iterator(seq_dir)) {
    const auto s = io::read_sequence(e.path().string());
    io::check_sequence_images(s);
    EXPECT_GE(s.frames.size(), 5u);  // radius 3 on both sides, clipped at the last frame
    EXPECT_LE(s.frames.size(), 6u);
  }
  fs::remove_all(base);
}

// Issue 29: NaN passed the command line's range checks (all-black images, an empty test
// split): every option is refused before anything is written.
TEST(SynthWorld, NonFiniteOptionsAreRefusedBeforeAnythingIsWritten) {
  const auto dir = fs::temp_directory_path() / ("mvcnet_nan_world_" + std::to_string(getpid()));
  fs::remove_all(dir);
  for (const auto& [set, needle] :
       std::vector<std::pair<std::function<void(data::synth::DatasetOptions&)>, std::string>>{
           {[](auto& o) { o.sensor.rgb_noise = NAN; }, "--rgb-noise"},
           {[](auto& o) { o.test_fraction = NAN; }, "test_fraction"},
           {[](auto& o) { o.val_fraction = NAN; }, "test_fraction"}}) {
    auto o = world_options(3, 4, 16, 12, /*seed=*/1);
    o.out = dir.string();
    set(o);
    try {
      write_dataset(o);
      ADD_FAILURE() << "accepted " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir));
  }
}

// --sparse-labels (issue 28, NYUv2's situation): label images for the keyframes only
// (every K from K/2, listed in keyframes.txt), sequence files whose views are all
// unlabelled frames, and a validation split taken from the training scenes.
TEST(SynthWorld, ASparseLabelWorldLabelsOnlyItsKeyframesAndViewsAreUnlabelled) {
  const auto dir = fs::temp_directory_path() / ("mvcnet_sparse_world_" + std::to_string(getpid()));
  fs::remove_all(dir);
  auto o = world_options(8, 31, 48, 36, /*seed=*/7);
  o.keyframe_every = 10;  // keyframes 5, 15, 25
  o.radius = 12;          // wider than K: the neighbours' keyframes are in reach
  o.sparse_labels = true;
  o.val_fraction = 0.25;
  o.test_fraction = 0.25;
  o.out = dir.string();
  const auto summary = write_dataset(o);
  EXPECT_EQ(summary.train.size(), 4u);
  EXPECT_EQ(summary.val.size(), 2u);
  EXPECT_EQ(summary.test.size(), 2u);
  const auto splits = YAML::LoadFile((dir / "splits.yaml").string());
  std::set<std::string> seen;
  for (const char* split : {"train", "val", "test"})
    for (const auto& n : splits[split]) EXPECT_TRUE(seen.insert(n.as<std::string>()).second);
  EXPECT_EQ(seen.size(), 8u);
  EXPECT_EQ(splits["val"][0].as<std::string>(), "scene_004");  // after the training scenes
  for (const auto& scene : seen) {
    SCOPED_TRACE(scene);
    const auto d = dir / scene;
    std::set<std::string> labelled;
    for (const auto& e : fs::directory_iterator(d / "label"))
      labelled.insert(e.path().stem().string());
    std::vector<std::string> rgb;
    for (const auto& e : fs::directory_iterator(d / "rgb")) rgb.push_back(e.path().stem().string());
    std::sort(rgb.begin(), rgb.end());
    ASSERT_EQ(rgb.size(), 31u);
    const std::set<std::string> keyframes{rgb[5], rgb[15], rgb[25]};
    EXPECT_EQ(labelled, keyframes);
    std::ifstream list(d / "keyframes.txt");
    std::set<std::string> listed;
    for (std::string line; std::getline(list, line);)
      if (!line.empty() && line[0] != '#') listed.insert(line);
    EXPECT_EQ(listed, keyframes);
    int sequences = 0;
    for (const auto& e : fs::directory_iterator(d / "sequences")) {
      const auto seq = io::read_sequence(e.path().string());  // checks the files exist
      io::check_sequence_images(seq);
      EXPECT_TRUE(keyframes.count(fs::path(seq.keyframe_labels).stem().string()));
      for (const auto& f : seq.frames) {
        EXPECT_FALSE(labelled.count(fs::path(f.rgb).stem().string())) << f.rgb;
        EXPECT_LE(std::abs(f.offset), 12);
      }
      // Keyframe 15: frames 3..27 less itself and keyframes 5 and 25 = 22 views.
      if (fs::path(seq.keyframe_labels).stem() == rgb[15]) {
        EXPECT_EQ(seq.frames.size(), 22u);
      }
      ++sequences;
    }
    EXPECT_EQ(sequences, 3);
  }
  // Without --sparse-labels every frame is labelled and views may be keyframes (as before).
  o.sparse_labels = false;
  o.val_fraction = 0;
  o.out = (dir / "dense").string();
  write_dataset(o);
  int labels = 0;
  for (const auto& e : fs::directory_iterator(dir / "dense/scene_000/label"))
    labels += e.is_regular_file();
  EXPECT_EQ(labels, 31);
  EXPECT_FALSE(fs::exists(dir / "dense/scene_000/keyframes.txt"));
  EXPECT_FALSE(YAML::LoadFile((dir / "dense/splits.yaml").string())["val"]);
  // Splits that leave no training scene are refused.
  o.val_fraction = 0.5;
  o.test_fraction = 0.5;
  o.out = (dir / "none").string();
  EXPECT_THROW(write_dataset(o), std::invalid_argument);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvcnet::test
