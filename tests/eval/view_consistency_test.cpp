// Multi-view consistency (mvcnet-eval, the paper's claim (4)) on constructed cases whose
// answer is known: identical views agree everywhere, a view whose labels are permuted
// agrees on the classes the permutation keeps, a translated camera over a plane shifts
// the labels by a known number of pixels, and occluded, invalid or unseen pixels are not
// compared.
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "mvcnet/eval/evaluation_report.h"
#include "mvcnet/eval/view_consistency.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/sequence_file.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

constexpr int kW = 32, kH = 24;
constexpr double kPlane = 2.0;  // metres: a fronto-parallel wall

geometry::Pinhole camera() { return {40, 40, 15.5, 11.5, kW, kH}; }

cv::Mat pattern_labels() {
  cv::Mat l(kH, kW, CV_8U);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) l.at<uint8_t>(v, u) = uint8_t((u * 7 + v * 3) % 13 + 1);
  return l;
}

cv::Mat plane_depth(float z = float(kPlane)) { return cv::Mat(kH, kW, CV_32F, cv::Scalar(z)); }

// 1 <-> 2 and 3 -> 4 -> 5 -> 3; every other class stays.
uint8_t permuted(uint8_t l) {
  const uint8_t p[] = {0, 2, 1, 4, 5, 3};
  return l <= 5 ? p[l] : l;
}

cv::Mat permute(const cv::Mat& labels) {
  cv::Mat out = labels.clone();
  for (auto it = out.begin<uint8_t>(); it != out.end<uint8_t>(); ++it) *it = permuted(*it);
  return out;
}

Eigen::Matrix4d translation(double x, double y, double z) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(x, y, z);
  return T;
}

TEST(ViewConsistency, IdenticalViewsAgreeOnEveryValidPixel) {
  const cv::Mat labels = pattern_labels();
  cv::Mat depth = plane_depth();
  depth.at<float>(5, 10) = 0;  // missing
  depth.at<float>(7, 20) = std::numeric_limits<float>::quiet_NaN();
  const auto a = eval::label_agreement(labels, depth, labels, depth, camera(),
                                       Eigen::Matrix4d::Identity(), 0.05);
  EXPECT_EQ(a.compared, kW * kH - 2);
  EXPECT_EQ(a.agree, a.compared);
}

TEST(ViewConsistency, APermutedViewAgreesOnTheClassesThePermutationKeeps) {
  const cv::Mat labels = pattern_labels();
  int64_t kept = 0;
  for (auto it = labels.begin<uint8_t>(); it != labels.end<uint8_t>(); ++it) kept += *it > 5;
  ASSERT_GT(kept, 0);
  ASSERT_LT(kept, kW * kH);
  const auto a = eval::label_agreement(labels, plane_depth(), permute(labels), plane_depth(),
                                       camera(), Eigen::Matrix4d::Identity(), 0.05);
  EXPECT_EQ(a.compared, kW * kH);
  EXPECT_EQ(a.agree, kept);
}

// The view 0.1 m to the right of the keyframe sees the wall 2 m away shifted by
// fx * 0.1 / 2 = 2 pixels to the left.
TEST(ViewConsistency, ATranslatedViewComparesTheSurfacePointsItSees) {
  const cv::Mat key = pattern_labels();
  cv::Mat view(kH, kW, CV_8U, cv::Scalar(99));  // the columns the keyframe does not see
  key(cv::Rect(2, 0, kW - 2, kH)).copyTo(view(cv::Rect(0, 0, kW - 2, kH)));
  cv::Mat key_depth = plane_depth();
  key_depth.at<float>(5, 10) = 0;
  const auto T = translation(0.1, 0, 0);
  auto a = eval::label_agreement(key, key_depth, view, plane_depth(), camera(), T, 0.05);
  EXPECT_EQ(a.compared, (kW - 2) * kH - 1);  // keyframe columns 0, 1 fall outside the view
  EXPECT_EQ(a.agree, a.compared);
  // Unshifted labels agree only where the pattern repeats after 2 columns (never: 14 mod 13).
  a = eval::label_agreement(key, key_depth, key, plane_depth(), camera(), T, 0.05);
  EXPECT_EQ(a.agree, 0);

  // Occlusion: something 1 m away in view columns 10-13 hides keyframe columns 12-15;
  // 2.09 m in column 20 is the wall within 5 % (kept), 2.2 m in column 21 is not.
  cv::Mat view_depth = plane_depth();
  view_depth(cv::Rect(10, 0, 4, kH)).setTo(1.0);
  view_depth.col(20).setTo(2.09);
  view_depth.col(21).setTo(2.2);
  a = eval::label_agreement(key, key_depth, view, view_depth, camera(), T, 0.05);
  EXPECT_EQ(a.compared, (kW - 2) * kH - 1 - 4 * kH - kH);
  EXPECT_EQ(a.agree, a.compared);
  // Tolerance 0: only exact depths are the same surface.
  a = eval::label_agreement(key, key_depth, view, view_depth, camera(), T, 0.0);
  EXPECT_EQ(a.compared, (kW - 2) * kH - 1 - 4 * kH - 2 * kH);

  // Behind the view's camera: nothing to compare.
  a = eval::label_agreement(key, key_depth, view, plane_depth(), camera(), translation(0, 0, 3),
                            0.05);
  EXPECT_EQ(a.compared, 0);
}

// mvcnet-eval end to end on a sequence written to disk: two fused views of the
// keyframe's own images (identity poses), one predicting its labels, one them permuted.
class ConsistencyReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mvcnet_consistency_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    for (const char* d : {"data", "pred/single", "pred/fused", "pred/views/room_0.000000", "gt"})
      fs::create_directories(dir_ / d);
    labels_ = pattern_labels();
    io::write_png((dir_ / "data/rgb.png").string(), cv::Mat(kH, kW, CV_8UC3, cv::Scalar(90)));
    io::write_depth_png((dir_ / "data/depth.png").string(), plane_depth(), 5000);
    io::write_png((dir_ / "data/labels.png").string(), labels_);
    io::Sequence s;
    s.dataset = (dir_ / "data").string();
    s.camera = camera();
    s.keyframe_rgb = "rgb.png", s.keyframe_depth = "depth.png", s.keyframe_labels = "labels.png";
    s.T_world_key = Eigen::Matrix4d::Identity();
    for (int offset : {1, 2}) {
      io::SequenceFrame f;
      f.offset = offset;
      f.timestamp = offset;
      f.rgb = "rgb" + std::to_string(offset) + ".png",
      f.depth = "depth.png";  // one image per frame
      io::write_png((dir_ / "data" / f.rgb).string(), cv::Mat(kH, kW, CV_8UC3, cv::Scalar(90)));
      s.frames.push_back(f);
    }
    // The keyframe's name (io::keyframe_name): its scene folder and its timestamp.
    fs::create_directories(dir_ / "room" / "sequences");
    sequence_ = (dir_ / "room" / "sequences" / "0.yaml").string();
    io::write_sequence(sequence_, s);
    // Fused labels: the keyframe's, but class 13 where the pattern has 6.
    fused_ = labels_.clone();
    fused_.setTo(13, labels_ == 6);
    io::write_png((dir_ / "gt/room_0.000000.png").string(), labels_);
    io::write_png((dir_ / "pred/single/room_0.000000.png").string(), labels_);
    io::write_png((dir_ / "pred/fused/room_0.000000.png").string(), fused_);
    io::write_png((dir_ / "pred/views/room_0.000000/0.png").string(), labels_);
    io::write_png((dir_ / "pred/views/room_0.000000/1.png").string(), permute(labels_));
    o_.pred = (dir_ / "pred").string();
    o_.gt = (dir_ / "gt").string();
    o_.out = (dir_ / "report").string();
    o_.class_names = std::vector<std::string>(13, "c");
    o_.progress = false;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The share of pixels where a equals b.
  static double share_equal(const cv::Mat& a, const cv::Mat& b) {
    return double(cv::countNonZero(a == b)) / double(a.total());
  }

  fs::path dir_;
  std::string sequence_;
  cv::Mat labels_, fused_;
  eval::EvaluateOptions o_;
};

TEST_F(ConsistencyReportTest, AveragesTheViewsForSingleAndFusedLabels) {
  const double kept = share_equal(labels_, permute(labels_));
  ASSERT_GT(kept, 0.1);
  ASSERT_LT(kept, 0.9);
  // The files named by mvcnet-fuse's summary.json ...
  std::ofstream(dir_ / "pred/summary.json")
      << "{\"keyframes\": 1, \"sequence_files\": {\"room_0.000000\": \"" << sequence_ << "\"}}\n";
  auto ev = eval::evaluate_predictions(o_);
  ASSERT_TRUE(ev.consistency.has_value());
  EXPECT_EQ(ev.consistency->keyframes, 1);
  EXPECT_EQ(ev.consistency->views, 2);
  EXPECT_EQ(ev.consistency->pixels, 2 * kW * kH);
  EXPECT_NEAR(ev.consistency->single, (1 + kept) / 2, 1e-12);
  EXPECT_NEAR(ev.consistency->fused,
              (share_equal(fused_, labels_) + share_equal(fused_, permute(labels_))) / 2, 1e-12);
  eval::write_report(ev, o_);
  std::ifstream md(dir_ / "report/report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  char expected[64];
  std::snprintf(expected, sizeof expected, "| %.2f |", 100 * (1 + kept) / 2);
  EXPECT_NE(text.find(expected), std::string::npos) << text;

  // ... or given as --sequences, which wins.
  fs::remove(dir_ / "pred/summary.json");
  o_.sequences = {sequence_};
  ev = eval::evaluate_predictions(o_);
  ASSERT_TRUE(ev.consistency.has_value());
  EXPECT_NEAR(ev.consistency->single, (1 + kept) / 2, 1e-12);
}

TEST_F(ConsistencyReportTest, ErrorsNameTheFile) {
  auto error = [&] {
    try {
      eval::evaluate_predictions(o_);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // No summary.json and no --sequences.
  auto e = error();
  EXPECT_NE(e.find("no sequence file for keyframe 'room_0.000000'"), std::string::npos) << e;
  EXPECT_NE(e.find("--sequences"), std::string::npos) << e;
  // A view file named after no frame.
  o_.sequences = {sequence_};
  io::write_png((dir_ / "pred/views/room_0.000000/7.png").string(), labels_);
  e = error();
  EXPECT_NE(e.find("7.png: not named after a frame of " + sequence_), std::string::npos) << e;
  fs::remove(dir_ / "pred/views/room_0.000000/7.png");
  // A view of another size.
  io::write_png((dir_ / "pred/views/room_0.000000/1.png").string(),
                cv::Mat(4, 4, CV_8U, cv::Scalar(1)));
  e = error();
  EXPECT_NE(e.find("1.png"), std::string::npos) << e;
  // No views at all: --sequences has nothing to do (an error); without it, no
  // consistency and no error.
  fs::remove_all(dir_ / "pred/views");
  e = error();
  EXPECT_NE(e.find("--sequences is for the consistency, but there are no views"), std::string::npos)
      << e;
  o_.sequences.clear();
  EXPECT_FALSE(eval::evaluate_predictions(o_).consistency.has_value());
}

}  // namespace
}  // namespace mvcnet::test
