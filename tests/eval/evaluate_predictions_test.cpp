// mvcnet-eval's folders: prediction sets against label PNGs and sequence files, the
// report's numbers, pictures and errors.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mvcnet/eval/class_names.h"
#include "mvcnet/eval/evaluation_report.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/provenance.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

cv::Mat labels(int w, int h, std::vector<uint8_t> v) {
  return cv::Mat(h, w, CV_8U, v.data()).clone();
}

class EvaluateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mvcnet_eval_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    for (const char* d : {"pred/single", "pred/fused", "gt"}) fs::create_directories(dir_ / d);
    // Two images, 4x2 each, 3 classes. single is the hand-computed case of
    // confusion_matrix_test split in two; fused is perfect.
    io::write_png((dir_ / "gt/a.png").string(), labels(4, 2, {1, 1, 1, 2, 2, 3, 0, 3}));
    io::write_png((dir_ / "pred/single/a.png").string(), labels(4, 2, {1, 2, 1, 2, 2, 1, 3, 0}));
    io::write_png((dir_ / "pred/fused/a.png").string(), labels(4, 2, {1, 1, 1, 2, 2, 3, 1, 3}));
    io::write_png((dir_ / "gt/b.png").string(), labels(4, 2, {3, 3, 3, 3, 2, 2, 2, 2}));
    io::write_png((dir_ / "pred/single/b.png").string(), labels(4, 2, {3, 3, 3, 3, 2, 2, 2, 2}));
    io::write_png((dir_ / "pred/fused/b.png").string(), labels(4, 2, {3, 3, 3, 3, 2, 2, 2, 2}));
    o_.pred = (dir_ / "pred").string();
    o_.gt = (dir_ / "gt").string();
    o_.out = (dir_ / "report").string();
    o_.class_names = {"bed", "books", "ceiling"};
    o_.method = "FuseNet";
    o_.progress = false;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  eval::EvaluateOptions o_;
};

TEST_F(EvaluateTest, ScoresBothSetsAndWritesTheReport) {
  const auto ev = eval::evaluate_predictions(o_);
  eval::write_report(ev, o_);
  ASSERT_EQ(ev.sets.size(), 2u);
  EXPECT_EQ(ev.sets[0].name, "single");
  EXPECT_EQ(ev.images, (std::vector<std::string>{"a", "b"}));
  // single: a gives c(1,1)=2 c(1,2)=1 c(2,2)=2 c(3,1)=1 c(3,none)=1; b adds c(3,3)=4 c(2,2)=4.
  //   pixel accuracy (4+8)/15; IoU 1: 2/(3+3-2); 2: 6/(6+7-6); 3: 4/(6+4-4).
  const auto& s = ev.sets[0].scores;
  EXPECT_DOUBLE_EQ(s.pixel_accuracy, 12.0 / 15);
  EXPECT_DOUBLE_EQ(s.mean_iou, (2.0 / 4 + 6.0 / 7 + 4.0 / 6) / 3);
  EXPECT_DOUBLE_EQ(s.class_accuracy, (2.0 / 3 + 6.0 / 6 + 4.0 / 6) / 3);
  EXPECT_DOUBLE_EQ(ev.sets[1].scores.pixel_accuracy, 1.0);  // the void pixel does not count
  EXPECT_DOUBLE_EQ(ev.sets[1].scores.mean_iou, 1.0);

  const YAML::Node r = YAML::LoadFile((dir_ / "report/report.json").string());
  EXPECT_EQ(r["images"].as<int>(), 2);
  EXPECT_EQ(r["provenance"]["version"].as<std::string>(), io::project_version());
  EXPECT_NEAR(r["sets"]["single"]["pixel_accuracy"].as<double>(), 0.8, 1e-9);
  EXPECT_NEAR(r["sets"]["single"]["iou"]["books"].as<double>(), 6.0 / 7, 1e-9);
  EXPECT_NEAR(r["sets"]["fused"]["mean_iou"].as<double>(), 1.0, 1e-9);
  std::stringstream md;
  md << std::ifstream(dir_ / "report/report.md").rdbuf();
  EXPECT_NE(md.str().find("| FuseNet (single view) | 80.00 |"), std::string::npos) << md.str();
  EXPECT_NE(md.str().find("| FuseNet (fused) | 100.00 | 100.00 | 100.00 |"), std::string::npos);
  for (const char* f :
       {"confusion_single.png", "confusion_fused.png", "errors/single/a.png", "errors/fused/b.png"})
    EXPECT_TRUE(fs::is_regular_file(dir_ / "report" / f)) << f;
  // confusions.json: each image's counts (row-major [K][K+1], column 0 = no label), the
  // hand-computed ones of a above; a's and b's sum is the whole matrix.
  const YAML::Node cj = YAML::LoadFile((dir_ / "report/confusions.json").string());
  EXPECT_EQ(cj["classes"].size(), 3u);
  EXPECT_EQ(cj["sets"]["single"]["a"].as<std::vector<int64_t>>(),
            (std::vector<int64_t>{0, 2, 1, 0, 0, 0, 2, 0, 1, 1, 0, 0}));
  for (const char* set : {"single", "fused"}) {
    const auto a = cj["sets"][set]["a"].as<std::vector<int64_t>>();
    const auto b = cj["sets"][set]["b"].as<std::vector<int64_t>>();
    const auto& total = ev.sets[std::string(set) == "single" ? 0 : 1].confusion.counts();
    ASSERT_EQ(a.size(), total.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i] + b[i], total[i]) << set << " " << i;
  }
  // The error map marks the wrong pixel (a: x=1, y=0) red and the void pixel black.
  const cv::Mat err = io::read_color((dir_ / "report/errors/single/a.png").string());
  EXPECT_EQ(err.at<cv::Vec3b>(1, 2), cv::Vec3b(0, 0, 0));
  EXPECT_NE(err.at<cv::Vec3b>(0, 1), err.at<cv::Vec3b>(0, 0));
}

TEST_F(EvaluateTest, GroundTruthIsResizedToThePredictions) {
  // a.png at twice the size (nearest-neighbour upsampling) gives the same scores.
  cv::Mat big;
  cv::resize(io::read_labels((dir_ / "gt/a.png").string()), big, {8, 4}, 0, 0, cv::INTER_NEAREST);
  io::write_png((dir_ / "gt/a.png").string(), big);
  const auto ev = eval::evaluate_predictions(o_);
  EXPECT_TRUE(ev.resized_truth);
  EXPECT_DOUBLE_EQ(ev.sets[0].scores.pixel_accuracy, 12.0 / 15);
}

// Issue 29: ground truth of another size was resized with OpenCV's top-left nearest
// rule, where fusion and training use the pixel centre (data::resize_nearest), so a
// perfect prediction scored below 100 %. At a third of the size, each prediction pixel's
// centre is the centre of the middle one of 3 ground-truth pixels (label 2 here, hand
// computed), where the top-left rule takes the first (label 1).
TEST_F(EvaluateTest, GroundTruthIsResizedByThePipelinesRuleAndAnotherAspectIsRefused) {
  cv::Mat gt(6, 12, CV_8U);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 12; ++x) gt.at<uint8_t>(y, x) = uint8_t(x % 3 == 1 && y % 3 == 1 ? 2 : 1);
  for (const char* name : {"a", "b"}) {
    io::write_png((dir_ / "gt" / (std::string(name) + ".png")).string(), gt);
    for (const char* set : {"single", "fused"})
      io::write_png((dir_ / "pred" / set / (std::string(name) + ".png")).string(),
                    cv::Mat(2, 4, CV_8U, cv::Scalar(2)));
  }
  const auto ev = eval::evaluate_predictions(o_);
  EXPECT_TRUE(ev.resized_truth);
  EXPECT_DOUBLE_EQ(ev.sets[0].scores.pixel_accuracy, 1.0);
  EXPECT_DOUBLE_EQ(ev.sets[1].scores.mean_iou, 1.0);
  io::write_png((dir_ / "gt/b.png").string(), cv::Mat(3, 8, CV_8U, cv::Scalar(2)));  // not 2:1
  try {
    eval::evaluate_predictions(o_);
    ADD_FAILURE() << "accepted ground truth of another aspect ratio";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("gt/b.png: ground truth of 8x3 is another aspect ratio"),
              std::string::npos)
        << e.what();
  }
}

// Issue 29: a stopped mvcnet-fuse's folder (no summary.json, some keyframes) was scored
// as if complete.
TEST_F(EvaluateTest, AnUnfinishedOrAlteredFuseFolderIsRefused) {
  std::ofstream(dir_ / "pred" / ".mvcnet-output") << "mvcnet-fuse\n";
  auto message = [&] {
    try {
      eval::evaluate_predictions(o_);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message().find("an unfinished mvcnet-fuse output (no summary.json, 2 keyframes"),
            std::string::npos)
      << message();
  std::ofstream(dir_ / "pred" / "summary.json") << "{\"keyframes\": 3}\n";
  EXPECT_NE(message().find("/ holds 2 predictions, its summary.json counts 3"), std::string::npos)
      << message();
  std::ofstream(dir_ / "pred" / "summary.json") << "{\"keyframes\": 2}\n";
  EXPECT_EQ(message(), "accepted");
  // A folder of predictions not written by mvcnet-fuse needs no summary.
  fs::remove(dir_ / "pred" / "summary.json");
  fs::remove(dir_ / "pred" / ".mvcnet-output");
  EXPECT_EQ(message(), "accepted");
}

TEST_F(EvaluateTest, ErrorsNameTheFile) {
  fs::remove(dir_ / "gt/b.png");
  try {
    eval::evaluate_predictions(o_);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("single/b.png: no ground truth named 'b'"),
              std::string::npos)
        << e.what();
  }
  io::write_png((dir_ / "gt/b.png").string(), labels(4, 2, {3, 3, 3, 3, 2, 2, 2, 2}));
  io::write_png((dir_ / "pred/fused/b.png").string(), labels(4, 2, {9, 3, 3, 3, 2, 2, 2, 2}));
  try {
    eval::evaluate_predictions(o_);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("fused/b.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("label 9"), std::string::npos) << e.what();
  }
  fs::remove(dir_ / "pred/fused/b.png");
  EXPECT_THROW(eval::evaluate_predictions(o_), std::runtime_error);  // b missing from fused/
}

// Issue 29: a class file with a repeated name wrote duplicate JSON keys, and '|' broke
// report.md's table.
TEST(ClassNames, ARepeatedNameOrABarIsRefusedNamingTheLine) {
  const auto f = fs::temp_directory_path() / "mvcnet_class_names_test.txt";
  auto message = [&](const std::string& text) {
    std::ofstream(f) << text;
    try {
      return std::to_string(eval::class_names_from(f.string()).size());
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
  };
  EXPECT_EQ(message("# mine\nbed\n\nchair\n"), "2");
  EXPECT_NE(
      message("bed\nchair\n bed \n").find(":3: class name 'bed' is given twice (lines 1 and 3)"),
      std::string::npos);
  EXPECT_NE(message("bed\nta|ble\n").find(":2: class name 'ta|ble'"), std::string::npos);
  fs::remove(f);
}

TEST(Json, EscapesAndWritesNullForNonFinite) {
  io::Json j = io::Json::object()
                   .set("name", "a \"quoted\"\nline\\")
                   .set("nan", std::nan(""))
                   .set("list", std::vector<int>{1, 2})
                   .set("missing", std::optional<double>{});
  EXPECT_EQ(j.dump(),
            "{\"name\": \"a \\\"quoted\\\"\\nline\\\\\", \"nan\": null, \"list\": [1, 2], "
            "\"missing\": null}");
  const YAML::Node back = YAML::Load(j.dump(2));
  EXPECT_EQ(back["name"].as<std::string>(), "a \"quoted\"\nline\\");
}

}  // namespace
}  // namespace mvcnet::test
