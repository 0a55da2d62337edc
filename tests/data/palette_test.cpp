#include <gtest/gtest.h>

#include <set>
#include <tuple>

#include "mvcnet/io/palette.h"

namespace mvcnet::test {
namespace {

TEST(Palette, PaperColoursErrorMapsAndDepthMaps) {
  cv::Mat labels(1, 4, CV_8U);
  labels.at<uint8_t>(0, 0) = 0;   // void
  labels.at<uint8_t>(0, 1) = 1;   // bed FDE728
  labels.at<uint8_t>(0, 2) = 12;  // wall D145C1
  labels.at<uint8_t>(0, 3) = 40;  // outside the 13 classes
  const cv::Mat c = io::colorize_labels(labels);
  EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(c.at<cv::Vec3b>(0, 1), cv::Vec3b(0x28, 0xE7, 0xFD));  // BGR
  EXPECT_EQ(c.at<cv::Vec3b>(0, 2), cv::Vec3b(0xC1, 0x45, 0xD1));
  EXPECT_EQ(c.at<cv::Vec3b>(0, 3), cv::Vec3b(128, 128, 128));
  // Every class has its own colour.
  std::set<std::tuple<int, int, int>> colours;
  for (const auto& p : io::nyu13_palette_rgb()) colours.insert({p[0], p[1], p[2]});
  EXPECT_EQ(colours.size(), 14u);

  cv::Mat pred = labels.clone();
  pred.at<uint8_t>(0, 2) = 5;
  const cv::Mat e = io::error_map(pred, labels);
  EXPECT_EQ(e.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));     // void: black
  EXPECT_NE(e.at<cv::Vec3b>(0, 1), e.at<cv::Vec3b>(0, 2));  // right vs wrong
  EXPECT_GT(e.at<cv::Vec3b>(0, 2)[2], 200);                 // wrong: red

  cv::Mat depth(1, 3, CV_32F);
  depth.at<float>(0, 0) = 0, depth.at<float>(0, 1) = 1, depth.at<float>(0, 2) = 4;
  const cv::Mat d = io::colorize_depth(depth, 5.0);
  EXPECT_EQ(d.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(d.at<cv::Vec3b>(0, 1), d.at<cv::Vec3b>(0, 2));
}

}  // namespace
}  // namespace mvcnet::test
