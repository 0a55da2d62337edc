// mvcnet-fuse: the chunked fusion of sampled views equals Bayesian fusion of all of them
// at once, the single-view output is the keyframe's own prediction, and the files.
#include <gtest/gtest.h>

#include <fstream>
#include <numeric>

#include "mvcnet/data/image_tensor.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/eval/evaluate_predictions.h"
#include "mvcnet/fusion/fuse_sequences.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/npy.h"
#include "mvcnet/io/npy_floats.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/model/bayesian_fusion.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/predictor.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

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

TEST_F(FuseTest, ChunkedFusionOfSampledViewsEqualsFusingThemAtOnce) {
  auto predictor = model::Predictor::load(ckpt_);
  fusion::FuseOptions o;
  o.sequences = {tiny_world().string()};
  o.out = (dir_ / "out").string();
  o.views = 4;
  o.batch = 3;  // two network calls per keyframe
  o.probabilities = true;
  o.progress = false;
  const auto s = fusion::fuse_sequences(*predictor, o);
  const auto files = data::SequenceDataset::find_sequence_files({tiny_world().string()});
  EXPECT_EQ(s.keyframes, int(files.size()));
  EXPECT_DOUBLE_EQ(s.views_per_keyframe, 4.0);

  // Independently, for every keyframe: the same sampled frames fused in one call.
  const data::SequenceDataset d(files, 64, 48);
  int64_t differing = 0, total = 0, changed = 0;
  for (int64_t i = 0; i < d.size(); ++i) {
    const auto& seq = d.sequence(i);
    std::vector<int> order(seq.frames.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return seq.frames[a].offset < seq.frames[b].offset; });
    const auto key = d.keyframe(i);
    std::vector<torch::Tensor> rgb{key.rgb}, depth{key.depth}, T{torch::eye(4)};
    for (int k : fusion::uniform_views(int(order.size()), 4)) {
      const auto v = d.frame(i, order[k]);
      rgb.push_back(v.rgb);
      depth.push_back(v.depth);
      const Eigen::Matrix<float, 4, 4, Eigen::RowMajor> m =
          geometry::rigid_inverse(seq.frames[order[k]].T_key_frame).cast<float>();
      T.push_back(torch::from_blob(const_cast<float*>(m.data()), {4, 4}, torch::kFloat).clone());
    }
    const auto scores = predictor->scores(torch::stack(rgb), torch::stack(depth));
    // Every fused view's own labels, named by its frame index, for the consistency.
    const auto chosen = fusion::uniform_views(int(order.size()), 4);
    for (size_t k = 0; k < chosen.size(); ++k) {
      const auto view = dir_ / "out/views" / io::sequence_name(d.file(i)) /
                        (std::to_string(order[chosen[k]]) + ".png");
      ASSERT_TRUE(fs::is_regular_file(view)) << view;
      EXPECT_EQ(cv::countNonZero(io::read_labels(view.string()) !=
                                 data::label_image(scores[int64_t(k) + 1].argmax(0) + 1)),
                0)
          << view;
    }
    const auto fused = model::bayesian_fuse(scores, torch::stack(depth), torch::stack(T), key.K,
                                            predictor->info().occlusion_tol);
    const std::string name = io::sequence_name(d.file(i));
    const cv::Mat single = io::read_labels((dir_ / "out/single" / (name + ".png")).string());
    const cv::Mat got = io::read_labels((dir_ / "out/fused" / (name + ".png")).string());
    EXPECT_EQ(cv::countNonZero(single != data::label_image(scores[0].argmax(0) + 1)), 0) << name;
    // Summation order differs (chunks): argmax may flip only on near ties.
    differing += cv::countNonZero(got != data::label_image(fused[0].argmax(0) + 1));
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
    const auto p = torch::from_blob(all.data() + header, {13, 48, 64}, torch::kFloat);
    EXPECT_TRUE(torch::allclose(p.sum(0), torch::ones({48, 64}), 1e-4, 1e-4));
    EXPECT_TRUE(torch::allclose(p, fused[0].softmax(0), 1e-4, 1e-5));
    // The keyframe's own probabilities, read back with the reader mvcnet-map uses.
    auto own = io::read_npy_floats((dir_ / "out/probabilities/single" / (name + ".npy")).string());
    ASSERT_EQ(own.shape, (std::vector<int64_t>{13, 48, 64}));
    EXPECT_TRUE(torch::allclose(torch::from_blob(own.values.data(), {13, 48, 64}, torch::kFloat),
                                scores[0].softmax(0), 1e-4, 1e-5));
  }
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
  e.gt = tiny_world().string();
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
