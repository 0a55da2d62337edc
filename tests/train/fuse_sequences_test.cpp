// mvcnet-fuse: the fused keyframe scores equal an independent computation of Bayesian
// fusion at the sequences' real poses (the views' scores warped with stock grid_sample,
// the warp, its invalid pixels and its occlusion test written here in stock ATen from the
// rule in docs/design.md's "Ops" and docs/conventions.md, summed), the single-view output
// is the keyframe's own prediction, and the files.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <functional>
#include <numeric>
#include <set>

#include "../common/test_failures.h"
#include "mvcnet/data/image_tensor.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/eval/evaluate_predictions.h"
#include "mvcnet/fusion/fuse_sequences.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/npy.h"
#include "mvcnet/io/npy_floats.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/predictor.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

// What the reference found over the keyframe pixels of every fused view.
struct WarpCounts {
  int64_t pixels = 0, seen = 0, no_depth = 0, outside = 0, occluded = 0;
};

// Which of the rule's parts the reference applies (all, but for the checks that it can
// fail: without invalid_depth, missing keyframe depth is filled with the median depth and
// seen, as an inpainting fusion would; without occlusion, no point is occluded).
struct Rules {
  bool invalid_depth = true, occlusion = true;
};

// A copy of the tiny world in which every frame that is no sequence's keyframe has an
// object in front of the scene: the depth of its central quarter 30% nearer. Keyframe
// points behind it are occluded in those frames (their depth disagrees by 30% > tol).
fs::path world_with_occluders(const fs::path& dir) {
  const fs::path world = dir / "world";
  fs::copy(tiny_world(), world, fs::copy_options::recursive);
  int painted = 0;
  for (const auto& scene : fs::directory_iterator(world)) {
    if (!fs::is_directory(scene.path() / "sequences")) continue;
    std::set<std::string> keyframes;
    for (const auto& s : fs::directory_iterator(scene.path() / "sequences"))
      keyframes.insert(s.path().stem().string() + ".png");
    for (const auto& d : fs::directory_iterator(scene.path() / "depth")) {
      if (keyframes.count(d.path().filename().string())) continue;
      cv::Mat depth = cv::imread(d.path().string(), cv::IMREAD_UNCHANGED);
      EXPECT_EQ(depth.type(), CV_16U) << d.path();
      cv::Mat block =
          depth(cv::Rect(depth.cols / 4, depth.rows / 4, depth.cols / 2, depth.rows / 2));
      block.convertTo(block, CV_16U, 0.7);
      EXPECT_TRUE(cv::imwrite(d.path().string(), depth));
      ++painted;
    }
  }
  EXPECT_GT(painted, 10);
  return world;
}

// The frames' part of Bayesian fusion, written independently of ops/ and model/: for each
// frame, every keyframe pixel (u, v) with depth Z is lifted to Z K^-1 [u v 1]^T, moved by
// T_frame_key and projected with K (pixel centres at integers). It sees nothing where the
// keyframe has no depth (0, NaN, negative, infinite), where the point is behind the frame's
// camera or projects outside [0, W-1] x [0, H-1] (within 1e-6 px counts as inside), or where
// it is occluded: one of the up to four frame pixels around the projection has a measured
// depth and none of the measured ones agrees with the point's depth z within tol * z. Where
// it sees, the frame's scores are sampled bilinearly with stock grid_sampler (zero padding,
// align_corners=True: -1 and +1 are the centres of the first and last pixel). Float64
// throughout. scores [F,K,H,W], key_depth [1,H,W], frame_depth [F,1,H,W], K [3,3] -> [K,H,W].
torch::Tensor reference_warped_sum(const torch::Tensor& scores, const torch::Tensor& key_depth,
                                   const torch::Tensor& frame_depth,
                                   const std::vector<Eigen::Matrix4d>& T_frame_key,
                                   const torch::Tensor& K, double tol, WarpCounts& counts,
                                   Rules rules = {}) {
  const int64_t F = scores.size(0), C = scores.size(1), H = scores.size(2), W = scores.size(3);
  const auto f64 = torch::TensorOptions().dtype(torch::kDouble);
  const auto Kd = K.to(torch::kDouble);
  auto Z = key_depth.to(torch::kDouble).reshape({H * W});
  const auto has_depth = torch::isfinite(Z) & (Z > 0);
  if (!rules.invalid_depth)  // the broken rule: missing depth filled in (inpainted)
    Z = torch::where(has_depth, Z, Z.index({has_depth}).median());
  const auto ys = torch::arange(H, f64).view({H, 1}).expand({H, W}).reshape({H * W});
  const auto xs = torch::arange(W, f64).view({1, W}).expand({H, W}).reshape({H * W});
  const auto rays = torch::inverse(Kd).matmul(torch::stack({xs, ys, torch::ones_like(xs)}));
  const auto X_key = rays * Z;  // [3, H*W]
  const double eps = 1e-6;
  auto sum = torch::zeros({C, H, W}, f64);
  for (int64_t f = 0; f < F; ++f) {
    const auto T = torch::from_blob(const_cast<double*>(T_frame_key[size_t(f)].data()), {4, 4}, f64)
                       .t()  // Eigen stores columns first
                       .clone();
    const auto X = T.slice(0, 0, 3).slice(1, 0, 3).matmul(X_key) + T.slice(0, 0, 3).slice(1, 3, 4);
    const auto z = X[2];
    const auto p = Kd.matmul(X);
    const auto us = p[0] / p[2], vs = p[1] / p[2];
    const auto in_front = z > 0;
    const auto inside = (us >= -eps) & (us <= W - 1 + eps) & (vs >= -eps) & (vs <= H - 1 + eps);
    auto valid = in_front & inside;
    if (rules.invalid_depth) valid = valid & has_depth;
    // Occlusion against the frame's measured depth around the (unsnapped) projection.
    const auto d = frame_depth[f].to(torch::kDouble).reshape({H * W});
    const auto x0 = torch::floor(torch::nan_to_num(us, -10, -10, -10)),
               y0 = torch::floor(torch::nan_to_num(vs, -10, -10, -10));
    auto measured_any = torch::zeros_like(valid), agrees_any = torch::zeros_like(valid);
    for (int dy = 0; dy <= 1; ++dy)
      for (int dx = 0; dx <= 1; ++dx) {
        const auto x = x0 + dx, y = y0 + dy;
        const auto in = (x >= 0) & (x <= W - 1) & (y >= 0) & (y <= H - 1);
        const auto at = (y.clamp(0, H - 1) * W + x.clamp(0, W - 1)).to(torch::kLong);
        const auto depth = d.index({at});
        const auto measured = in & torch::isfinite(depth) & (depth > 0);
        measured_any = measured_any | measured;
        agrees_any = agrees_any | (measured & ((z - depth).abs() <= tol * z));
      }
    const auto occluded = measured_any & ~agrees_any;
    counts.pixels += H * W;
    counts.no_depth += (~has_depth).sum().item<int64_t>();
    counts.outside += (has_depth & ~(in_front & inside)).sum().item<int64_t>();
    counts.occluded += (has_depth & in_front & inside & occluded).sum().item<int64_t>();
    if (rules.occlusion) valid = valid & ~occluded;
    counts.seen += valid.sum().item<int64_t>();
    auto grid = torch::stack({us.clamp(0, W - 1) * (2.0 / double(W - 1)) - 1,
                              vs.clamp(0, H - 1) * (2.0 / double(H - 1)) - 1},
                             -1);
    grid = torch::where(valid.unsqueeze(1), grid, torch::full({}, -2.0, f64)).view({1, H, W, 2});
    const auto sampled = torch::grid_sampler(scores.slice(0, f, f + 1).to(torch::kDouble), grid,
                                             /*bilinear*/ 0, /*zeros*/ 0, /*align_corners*/ true);
    sum += sampled[0] * valid.view({1, H, W}).to(torch::kDouble);
  }
  return sum;
}

// Fused scores are known from the written probabilities up to a constant per pixel:
// compares log(probabilities) and the reference scores, each less its mean over the
// classes. Allows `stray` pixels off by more than 1e-3 (a point within float rounding of a
// rule's threshold, where float32 and float64 decide differently).
void expect_fused_scores(const torch::Tensor& probabilities, const torch::Tensor& scores,
                         int64_t stray, const std::string& name) {
  auto lp = probabilities.to(torch::kDouble).log();
  lp = lp - lp.mean(0, true);
  const auto s = scores - scores.mean(0, true);
  const auto off = (lp - s).abs().amax(0);
  const int64_t far = (off > 1e-3).sum().item<int64_t>();
  EXPECT_LE(far, stray) << name << ": " << far << " pixels differ by more than 1e-3 (largest "
                        << off.max().item<double>() << ")";
  // Everywhere else, float32 rounding.
  EXPECT_LT(torch::where(off > 1e-3, torch::zeros_like(off), off).max().item<double>(), 2e-4)
      << name;
}

class FuseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / "mvcnet_fuse_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ckpt_ = (dir_ / "model.pt").string();
    write_tiny_model(ckpt_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string ckpt_;
};

TEST(UniformViews, SpreadsOverTheSequence) {
  EXPECT_EQ(fusion::uniform_views(5, 50), (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(fusion::uniform_views(9, 3), (std::vector<int>{0, 4, 8}));
  const auto v = fusion::uniform_views(100, 50);
  ASSERT_EQ(v.size(), 50u);
  EXPECT_EQ(v.front(), 0);
  EXPECT_EQ(v.back(), 99);
  for (size_t i = 1; i < v.size(); ++i) EXPECT_GT(v[i], v[i - 1]);
  EXPECT_TRUE(fusion::uniform_views(10, 0).empty());
}

TEST_F(FuseTest, FusedScoresAtTheRealPosesEqualAnIndependentWarpAndSum) {
  auto predictor = model::Predictor::load(ckpt_);
  const fs::path world = world_with_occluders(dir_);
  fusion::FuseOptions o;
  o.sequences = {world.string()};
  o.out = (dir_ / "out").string();
  o.views = 4;
  o.batch = 3;  // two network calls per keyframe
  o.probabilities = true;
  o.progress = false;
  const auto s = fusion::fuse_sequences(*predictor, o);
  const auto files = data::SequenceDataset::find_sequence_files({world.string()});
  EXPECT_EQ(s.keyframes, int(files.size()));
  EXPECT_DOUBLE_EQ(s.views_per_keyframe, 4.0);

  // Independently, for every keyframe: the sampled frames' scores (the network is not
  // what is tested here) warped and summed by reference_warped_sum.
  const data::SequenceDataset d(files, 64, 48);
  const double tol = predictor->info().occlusion_tol;
  int64_t differing = 0, total = 0, changed = 0;
  WarpCounts counts;
  for (int64_t i = 0; i < d.size(); ++i) {
    const auto& seq = d.sequence(i);
    std::vector<int> order(seq.frames.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return seq.frames[a].offset < seq.frames[b].offset; });
    const auto key = d.keyframe(i);
    std::vector<torch::Tensor> rgb{key.rgb}, depth{key.depth};
    std::vector<Eigen::Matrix4d> T;
    const auto chosen = fusion::uniform_views(int(order.size()), 4);
    for (int k : chosen) {
      const auto v = d.frame(i, order[k]);
      rgb.push_back(v.rgb);
      depth.push_back(v.depth);
      T.push_back(seq.frames[order[k]].T_key_frame.inverse());  // T_frame_key
    }
    const auto scores = predictor->scores(torch::stack(rgb), torch::stack(depth));
    // Every fused view's own labels, named by its frame index, for the consistency.
    for (size_t k = 0; k < chosen.size(); ++k) {
      const auto view = dir_ / "out/views" / io::sequence_name(d.file(i)) /
                        (std::to_string(order[chosen[k]]) + ".png");
      ASSERT_TRUE(fs::is_regular_file(view)) << view;
      EXPECT_EQ(cv::countNonZero(io::read_labels(view.string()) !=
                                 data::label_image(scores[int64_t(k) + 1].argmax(0) + 1)),
                0)
          << view;
    }
    const auto frame_depths =
        torch::stack(std::vector<torch::Tensor>(depth.begin() + 1, depth.end()));
    const auto fused =
        scores[0].to(torch::kDouble) +
        reference_warped_sum(scores.slice(0, 1), key.depth, frame_depths, T, key.K, tol, counts);
    const std::string name = io::sequence_name(d.file(i));
    const cv::Mat single = io::read_labels((dir_ / "out/single" / (name + ".png")).string());
    const cv::Mat got = io::read_labels((dir_ / "out/fused" / (name + ".png")).string());
    EXPECT_EQ(cv::countNonZero(single != data::label_image(scores[0].argmax(0) + 1)), 0) << name;
    // Rounding differs (float32 kernels, chunks): argmax may flip only on near ties.
    differing += cv::countNonZero(got != data::label_image(fused.argmax(0) + 1));
    changed += cv::countNonZero(got != single);
    total += got.total();
    EXPECT_EQ(cv::countNonZero(io::read_labels((dir_ / "out/gt" / (name + ".png")).string()) !=
                               data::label_image(key.labels)),
              0);
    for (const char* suffix : {"_single.png", "_fused.png", "_gt.png"})
      EXPECT_TRUE(fs::is_regular_file(dir_ / "out/color" / (name + suffix)));
    // The fused probabilities: a float32 [13,48,64] .npy summing to 1 per pixel.
    std::ifstream f(dir_ / "out/probabilities" / (name + ".npy"), std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(f)), {});
    ASSERT_EQ(all.substr(0, 6), "\x93NUMPY");
    const size_t header = 10 + (uint8_t(all[8]) | (uint8_t(all[9]) << 8));
    EXPECT_EQ(header % 64, 0u);
    EXPECT_NE(all.find("'shape': (13, 48, 64)"), std::string::npos);
    ASSERT_EQ(all.size() - header, size_t(13 * 48 * 64 * 4));
    const auto p = torch::from_blob(all.data() + header, {13, 48, 64}, torch::kFloat).clone();
    EXPECT_TRUE(torch::allclose(p.sum(0), torch::ones({48, 64}), 1e-4, 1e-4));
    expect_fused_scores(p, fused, /*stray=*/0, name);
    // The check can fail: the same reference without the occlusion test, or without the
    // invalid-depth rule, is found wrong on this keyframe's pixels.
    if (i == 0) {
      WarpCounts ignored;
      const auto no_occlusion = scores[0].to(torch::kDouble) +
                                reference_warped_sum(scores.slice(0, 1), key.depth, frame_depths, T,
                                                     key.K, tol, ignored, {true, false});
      EXPECT_FALSE(failures_of([&] { expect_fused_scores(p, no_occlusion, 0, name); }).empty());
      const auto any_depth = scores[0].to(torch::kDouble) +
                             reference_warped_sum(scores.slice(0, 1), key.depth, frame_depths, T,
                                                  key.K, tol, ignored, {false, true});
      EXPECT_FALSE(failures_of([&] { expect_fused_scores(p, any_depth, 0, name); }).empty());
    }
    // The keyframe's own probabilities, read back with the reader mvcnet-map uses.
    auto own = io::read_npy_floats((dir_ / "out/probabilities/single" / (name + ".npy")).string());
    ASSERT_EQ(own.shape, (std::vector<int64_t>{13, 48, 64}));
    EXPECT_TRUE(torch::allclose(torch::from_blob(own.values.data(), {13, 48, 64}, torch::kFloat),
                                scores[0].softmax(0), 1e-4, 1e-5));
  }
  // Every part of the rule was exercised at these poses: pixels seen, pixels without
  // keyframe depth, points outside a view (or behind it), occluded points.
  std::printf(
      "fused %lld keyframe pixels x views: %lld seen, %lld without depth, %lld outside, "
      "%lld occluded\n",
      (long long)counts.pixels, (long long)counts.seen, (long long)counts.no_depth,
      (long long)counts.outside, (long long)counts.occluded);
  EXPECT_GT(counts.seen, counts.pixels / 2);
  EXPECT_GT(counts.no_depth, 0);
  EXPECT_GT(counts.outside, 0);
  EXPECT_GT(counts.occluded, 0);
  EXPECT_LE(differing, total / 1000);
  EXPECT_GT(changed, total / 100);  // the other views did change the keyframe's labels
  EXPECT_TRUE(fs::is_regular_file(dir_ / "out/summary.json"));

  // mvcnet-eval scores the same against the written gt/ folder and against the sequence
  // files' keyframe labels.
  eval::EvaluateOptions e;
  e.pred = (dir_ / "out").string();
  e.class_names = model::nyu13_class_names();
  e.error_maps = false;
  e.progress = false;
  e.gt = (dir_ / "out/gt").string();
  const auto from_pngs = eval::evaluate_predictions(e);
  e.gt = world.string();
  const auto from_sequences = eval::evaluate_predictions(e);
  ASSERT_EQ(from_pngs.sets.size(), 2u);
  EXPECT_EQ(from_pngs.images.size(), files.size());
  for (size_t k = 0; k < 2; ++k)
    EXPECT_EQ(from_pngs.sets[k].confusion.counts(), from_sequences.sets[k].confusion.counts());
  // The consistency finds the sequences through summary.json.
  ASSERT_TRUE(from_pngs.consistency.has_value());
  EXPECT_EQ(from_pngs.consistency->keyframes, int64_t(files.size()));
  EXPECT_GT(from_pngs.consistency->views, 0);
  EXPECT_LE(from_pngs.consistency->views, 4 * int64_t(files.size()));
  EXPECT_GT(from_pngs.consistency->single, 0.0);
  EXPECT_LE(from_pngs.consistency->single, 1.0);
}

TEST_F(FuseTest, NoViewsLeavesTheSingleViewPrediction) {
  auto predictor = model::Predictor::load(ckpt_);
  fusion::FuseOptions o;
  o.sequences = {tiny_world().string()};
  o.out = (dir_ / "out0").string();
  o.views = 0;
  o.progress = false;
  fusion::fuse_sequences(*predictor, o);
  for (const auto& e : fs::directory_iterator(dir_ / "out0/single")) {
    const cv::Mat a = io::read_labels(e.path().string());
    const cv::Mat b = io::read_labels((dir_ / "out0/fused" / e.path().filename()).string());
    EXPECT_EQ(cv::countNonZero(a != b), 0);
  }
}

TEST_F(FuseTest, ModelFileErrorsNameTheFile) {
  const auto bogus = dir_ / "bogus.pt";
  std::ofstream(bogus) << "not a model";
  try {
    model::Predictor::load(bogus.string());
    FAIL() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bogus.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(model::Predictor::load((dir_ / "missing.pt").string()), std::runtime_error);
}

}  // namespace
}  // namespace mvcnet::test
