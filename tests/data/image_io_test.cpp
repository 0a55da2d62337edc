// The image readers check what a file holds (channels and bit depth) before using it:
// a wrong file is refused, naming it and what it holds, never converted silently.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <filesystem>

#include "mvcnet/io/image_io.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mvcnet_image_io_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string png(const std::string& name, int type) {
    cv::Mat m(4, 5, type);
    cv::randu(m, 0, 200);
    const auto path = (dir_ / name).string();
    EXPECT_TRUE(cv::imwrite(path, m));
    return path;
  }
  template <class F>
  std::string error_of(F f) {
    try {
      f();
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    ADD_FAILURE() << "no error";
    return "";
  }
  fs::path dir_;
};

// Issue 14: a 3-channel 16-bit depth PNG was read as grey (IMREAD_ANYDEPTH converts),
// so training ran on a fraction of the true depth.
TEST_F(ImageIo, DepthMustBeOneChannelOf16Bits) {
  const auto rgb16 = png("rgb16.png", CV_16UC3);
  const auto msg = error_of([&] { io::read_depth(rgb16, 5000); });
  EXPECT_NE(msg.find(rgb16 + ": depth must be a single-channel 16-bit image, got 3 channel(s) "
                             "of 16 bits"),
            std::string::npos)
      << msg;
  EXPECT_NE(error_of([&] {
              io::read_depth(png("grey8.png", CV_8UC1), 5000);
            }).find("got 1 channel(s) of 8 bits"),
            std::string::npos);
  const auto good = png("depth.png", CV_16UC1);
  const cv::Mat raw = cv::imread(good, cv::IMREAD_UNCHANGED);
  const cv::Mat metres = io::read_depth(good, 5000);
  EXPECT_FLOAT_EQ(metres.at<float>(2, 3), raw.at<uint16_t>(2, 3) / 5000.0f);
}

TEST_F(ImageIo, ColourMustBeThreeChannelsOf8Bits) {
  for (const int type : {CV_8UC1, CV_8UC4, CV_16UC3}) {
    const auto path = png("colour" + std::to_string(type) + ".png", type);
    const auto msg = error_of([&] { io::read_color(path); });
    EXPECT_NE(msg.find(path + ": colour must be an 8-bit image with 3 channels"), std::string::npos)
        << msg;
  }
  const auto good = png("colour.png", CV_8UC3);
  const cv::Mat read = io::read_color(good);
  EXPECT_EQ(cv::norm(read, cv::imread(good, cv::IMREAD_UNCHANGED), cv::NORM_INF), 0);
}

TEST_F(ImageIo, LabelsMustBeOneChannelOf8Bits) {
  for (const int type : {CV_8UC3, CV_16UC1}) {
    const auto path = png("labels" + std::to_string(type) + ".png", type);
    EXPECT_NE(error_of([&] { io::read_labels(path); }).find(path + ": labels must be"),
              std::string::npos);
  }
  EXPECT_NO_THROW(io::read_labels(png("labels.png", CV_8UC1)));
  const auto corrupt = (dir_ / "corrupt.png").string();
  std::FILE* f = std::fopen(corrupt.c_str(), "wb");
  std::fputs("\x89PNG\r\n\x1a\n not really", f);
  std::fclose(f);
  EXPECT_NE(error_of([&] { io::read_labels(corrupt); }).find(corrupt + ": cannot decode"),
            std::string::npos);
}

}  // namespace
}  // namespace mvcnet::test
