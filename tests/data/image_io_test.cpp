// The image readers check what a file holds (channels and bit depth) before using it:
// a wrong file is refused, naming it and what it holds, never converted silently.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>

#include "mvcnet/io/image_io.h"
#include "mvcnet/io/output_paths.h"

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

// A tool's own PNG is recognised by its tEXt chunk; the image reads back unchanged and a
// plain PNG (a user's picture) has no such text.
TEST_F(ImageIo, APngCarriesTheToolThatWroteIt) {
  cv::Mat m(6, 7, CV_8UC3);
  cv::randu(m, 0, 255);
  const auto tagged = (dir_ / "chart.png").string();
  io::write_png_with_text(tagged, m, "Software", "mvcnet-eval --compare");
  EXPECT_EQ(io::png_text(tagged, "Software"), "mvcnet-eval --compare");
  EXPECT_EQ(io::png_text(tagged, "Author"), "");
  EXPECT_EQ(cv::norm(io::read_color(tagged), m, cv::NORM_INF), 0);
  const auto plain = (dir_ / "photo.png").string();
  io::write_png(plain, m);
  EXPECT_EQ(io::png_text(plain, "Software"), "");
  std::ofstream(dir_ / "notes.png") << "not a png";
  EXPECT_EQ(io::png_text((dir_ / "notes.png").string(), "Software"), "");
}

// Issue 29: rerunning a tool into its own earlier output folder removed what other tools
// had written inside it (mvcnet-eval's default PRED/eval, a map, a training run).
TEST_F(ImageIo, ReplacingAnOutputFolderNeverRemovesAnotherRunInsideIt) {
  const auto out = dir_ / "fused";
  { const auto lock = io::claim_output_folder(out.string(), "--out", "mvcnet-fuse", {}); }
  fs::create_directories(out / "fused");
  fs::create_directories(out / "eval");
  std::ofstream(out / "eval" / ".mvcnet-output") << "mvcnet-eval\n";
  std::ofstream(out / "eval" / "report.json") << "{}";
  try {
    io::claim_output_folder(out.string(), "--out", "mvcnet-fuse", {});
    ADD_FAILURE() << "replaced a folder holding mvcnet-eval's output";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("the output of mvcnet-eval"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(fs::exists(out / "eval" / "report.json"));
  EXPECT_THROW(io::check_output_folder(out.string(), "--out", "mvcnet-fuse", {}),
               std::runtime_error);
  fs::remove_all(out / "eval");
  fs::create_directories(out / "run" / "checkpoints");  // a training run
  EXPECT_THROW(io::claim_output_folder(out.string(), "--out", "mvcnet-fuse", {}),
               std::runtime_error);
  fs::remove_all(out / "run");
  EXPECT_NO_THROW(io::claim_output_folder(out.string(), "--out", "mvcnet-fuse", {}));
  EXPECT_FALSE(fs::exists(out / "fused"));  // its own old outputs are replaced
}

}  // namespace
}  // namespace mvcnet::test
