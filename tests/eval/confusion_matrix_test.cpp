// Scores against a confusion matrix and metrics computed by hand.
#include <gtest/gtest.h>

#include "mvcnet/eval/confusion_matrix.h"

namespace mvcnet::test {
namespace {

using eval::ConfusionMatrix;

cv::Mat row_of(std::vector<uint8_t> v) {
  return cv::Mat(1, int(v.size()), CV_8U, v.data()).clone();
}

// truth 1 1 1 2 2 3 0 3, predicted 1 2 1 2 2 1 3 0 (0 = no label predicted):
// c(1,1)=2 c(1,2)=1 c(2,2)=2 c(3,1)=1 c(3,none)=1; the void pixel is skipped.
//   pixel accuracy 4/7; class accuracy (2/3 + 2/2 + 0/2) / 3 = 5/9;
//   IoU 1: 2/(3+3-2) = 1/2, IoU 2: 2/(2+3-2) = 2/3, IoU 3: 0/(2+0-0) = 0 -> mean 7/18.
TEST(ConfusionMatrix, MatchesHandComputedScores) {
  ConfusionMatrix c(3);
  c.add(row_of({1, 2, 1, 2, 2, 1, 3, 0}), row_of({1, 1, 1, 2, 2, 3, 0, 3}));
  EXPECT_EQ(c.at(1, 1), 2);
  EXPECT_EQ(c.at(1, 2), 1);
  EXPECT_EQ(c.at(2, 2), 2);
  EXPECT_EQ(c.at(3, 1), 1);
  EXPECT_EQ(c.at(3, 0), 1);
  EXPECT_EQ(c.at(3, 3), 0);
  const auto s = c.scores();
  EXPECT_EQ(s.pixels, 7);
  EXPECT_DOUBLE_EQ(s.pixel_accuracy, 4.0 / 7);
  EXPECT_DOUBLE_EQ(s.class_accuracy, 5.0 / 9);
  EXPECT_DOUBLE_EQ(*s.ious[0], 0.5);
  EXPECT_DOUBLE_EQ(*s.ious[1], 2.0 / 3);
  EXPECT_DOUBLE_EQ(*s.ious[2], 0.0);
  EXPECT_DOUBLE_EQ(s.mean_iou, 7.0 / 18);
  EXPECT_DOUBLE_EQ(s.frequency[0], 3.0 / 7);
  EXPECT_DOUBLE_EQ(s.frequency[2], 2.0 / 7);
}

TEST(ConfusionMatrix, AbsentClassesLeaveTheMeansUnlessPredicted) {
  // Class 4 never occurs: left out of both means. Class 3 is only predicted: its IoU
  // is 0 and counts, its accuracy is undefined.
  ConfusionMatrix c(4);
  c.add(row_of({1, 1, 3, 2}), row_of({1, 1, 1, 2}));
  const auto s = c.scores();
  EXPECT_FALSE(s.ious[3].has_value());
  EXPECT_FALSE(s.class_accuracies[3].has_value());
  EXPECT_FALSE(s.class_accuracies[2].has_value());
  ASSERT_TRUE(s.ious[2].has_value());
  EXPECT_DOUBLE_EQ(*s.ious[2], 0.0);
  EXPECT_DOUBLE_EQ(s.class_accuracy, (2.0 / 3 + 1.0) / 2);
  EXPECT_DOUBLE_EQ(s.mean_iou, (2.0 / 3 + 1.0 + 0.0) / 3);
}

TEST(ConfusionMatrix, AccumulatesOverImagesLikeOneBigImage) {
  ConfusionMatrix a(3), b(3);
  a.add(row_of({1, 2, 1, 2}), row_of({1, 1, 1, 2}));
  a.add(row_of({2, 1, 3, 0}), row_of({2, 3, 0, 3}));
  b.add(row_of({1, 2, 1, 2, 2, 1, 3, 0}), row_of({1, 1, 1, 2, 2, 3, 0, 3}));
  EXPECT_EQ(a.counts(), b.counts());
}

TEST(ConfusionMatrix, BadInputIsAnError) {
  ConfusionMatrix c(3);
  EXPECT_THROW(c.add(row_of({4}), row_of({1})), std::out_of_range);
  EXPECT_THROW(c.add(row_of({1}), row_of({9})), std::out_of_range);
  EXPECT_THROW(c.add(row_of({1, 1}), row_of({1})), std::invalid_argument);
  EXPECT_THROW(c.add(cv::Mat(1, 1, CV_16U, cv::Scalar(1)), row_of({1})), std::invalid_argument);
  EXPECT_THROW(ConfusionMatrix(0), std::invalid_argument);
  try {
    c.add(row_of({7}), row_of({1}));
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("label 7 in the prediction"), std::string::npos);
  }
}

}  // namespace
}  // namespace mvcnet::test
