#include <gtest/gtest.h>
#include <hdf5.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "mvcnet/data/nyu/class_maps.h"
#include "mvcnet/data/nyu/nyu_labeled.h"
#include "mvcnet/data/nyu/nyu_raw.h"
#include "mvcnet/io/image_io.h"
#include "nyu_fixtures.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;
namespace nyu = mvcnet::data::nyu;

fs::path shared_data() {
  const fs::path p = fs::path(MVCNET_SOURCE_DIR) / ".." / "shared" / "data";
  return fs::is_directory(p) ? fs::canonical(p) : fs::path();
}
#define REQUIRE_SHARED_DATA(dir)                                             \
  const fs::path dir = shared_data();                                        \
  if (dir.empty())                                                           \
  GTEST_SKIP() << "../shared/data is not beside this clone: real-data test " \
                  "skipped"

TEST(NyuRaw, TheRealDepthDumpIsLittleEndianAndConvertsToMetres) {
  REQUIRE_SHARED_DATA(data);
  const cv::Mat raw = nyu::read_raw_depth((data / "single_frames/NYU_depth.pgm").string());
  ASSERT_EQ(raw.size(), cv::Size(640, 480));
  double lo, hi;
  cv::minMaxLoc(raw, &lo, &hi);
  EXPECT_GE(lo, 800);  // read big-endian these would be garbage
  EXPECT_EQ(hi, 2047);
  const cv::Mat m = nyu::raw_depth_to_metres(raw);
  std::vector<float> valid;
  for (int v = 0; v < m.rows; ++v)
    for (int u = 0; u < m.cols; ++u)
      if (m.at<float>(v, u) > 0) valid.push_back(m.at<float>(v, u));
  ASSERT_GT(valid.size(), m.total() / 2);
  std::nth_element(valid.begin(), valid.begin() + valid.size() / 2, valid.end());
  EXPECT_NEAR(valid[valid.size() / 2], 3.2, 0.3);
  EXPECT_GE(*std::min_element(valid.begin(), valid.end()), 0.7);
  EXPECT_LE(*std::max_element(valid.begin(), valid.end()), 7.0);
  EXPECT_EQ(io::read_color((data / "single_frames/NYU_color.ppm").string()).size(),
            cv::Size(640, 480));
  // Registered into the colour camera, most of the image keeps a depth.
  const cv::Mat reg = nyu::register_depth_to_rgb(m);
  EXPECT_GT(cv::countNonZero(reg), 0.6 * 640 * 480);
}

TEST(NyuRaw, RegistrationMovesPointsByTheCalibratedBaseline) {
  nyu::Calibration c;
  cv::Mat depth(480, 640, CV_32F, cv::Scalar(2.0f));
  depth(cv::Rect(300, 220, 40, 40)).setTo(1.0f);  // a near square around the optical axis
  const cv::Mat reg = nyu::register_depth_to_rgb(depth, c);
  // Where the square's centre should land (pinhole; distortion is tiny near the centre).
  double u_depth = 319.5, v_depth = 239.5;
  const double X = (u_depth - c.depth.cx) / c.depth.fx, Y = (v_depth - c.depth.cy) / c.depth.fy;
  const double* R = c.R_rgb_depth;
  const double xr = R[0] * X + R[1] * Y + R[2] + c.t_rgb_depth[0],
               yr = R[3] * X + R[4] * Y + R[5] + c.t_rgb_depth[1],
               zr = R[6] * X + R[7] * Y + R[8] + c.t_rgb_depth[2];
  const double u = c.rgb.fx * xr / zr + c.rgb.cx, v = c.rgb.fy * yr / zr + c.rgb.cy;
  cv::Mat near = (reg > 0.5f) & (reg < 1.5f);
  const cv::Moments mo = cv::moments(near, true);
  ASSERT_GT(mo.m00, 500);
  EXPECT_NEAR(mo.m10 / mo.m00, u, 3.0);
  EXPECT_NEAR(mo.m01 / mo.m00, v, 3.0);
  // The colour camera sits 2.5 cm to the +x side: at 1 m points land 2.5 cm * fx (13 px)
  // left of where a camera without the baseline would see them.
  const double u_no_baseline =
      c.rgb.fx * (R[0] * X + R[1] * Y + R[2]) / (R[6] * X + R[7] * Y + R[8]) + c.rgb.cx;
  EXPECT_NEAR(u_no_baseline - u, 0.025 * c.rgb.fx, 1.0);
  // The far plane stays at 2 m (the rotation is a fraction of a degree).
  cv::Mat far = reg > 1.5f;
  EXPECT_NEAR(cv::mean(reg, far)[0], 2.0, 0.02);
  EXPECT_NEAR(nyu::raw_timestamp("r-1294439283.377657-2919325340.ppm"), 1294439283.377657, 1e-6);
  EXPECT_THROW(nyu::raw_timestamp("rgb.ppm"), std::runtime_error);
  EXPECT_THROW(nyu::read_raw_depth("/nonexistent/d-1.pgm"), std::runtime_error);
}

TEST(NyuClassMaps, TablesLookupTablesAndSplits) {
  const auto& to13 = nyu::label_map(nyu::ClassSet::k13);
  const auto& to40 = nyu::label_map(nyu::ClassSet::k40);
  ASSERT_EQ(to13.size(), 895u);
  EXPECT_EQ(to13[0], 0);
  EXPECT_EQ(to40[1], 40);  // book -> otherprop
  EXPECT_EQ(to13[1], 7);   // -> objects
  EXPECT_EQ(to13[3], 6);   // cabinet -> furniture
  for (size_t i = 1; i < to13.size(); ++i) {
    EXPECT_GE(to13[i], 1);
    EXPECT_LE(to13[i], 13);
  }
  const auto& names = nyu::class_names(nyu::ClassSet::k13);
  ASSERT_EQ(names.size(), 13u);
  EXPECT_EQ(names[0], "bed");
  EXPECT_EQ(names[11], "wall");
  EXPECT_EQ(nyu::class_names(nyu::ClassSet::k40).size(), 40u);
  cv::Mat raw(1, 5, CV_16U);
  raw.at<uint16_t>(0, 0) = 0, raw.at<uint16_t>(0, 1) = 1, raw.at<uint16_t>(0, 2) = 3,
                      raw.at<uint16_t>(0, 3) = 894, raw.at<uint16_t>(0, 4) = 7;
  const cv::Mat m = nyu::remap_labels(raw, nyu::ClassSet::k13);
  EXPECT_EQ(m.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(m.at<uint8_t>(0, 1), 7);
  EXPECT_EQ(m.at<uint8_t>(0, 2), 6);
  EXPECT_EQ(m.at<uint8_t>(0, 3), to13[894]);
  EXPECT_EQ(m.at<uint8_t>(0, 4), to13[7]);
  raw.at<uint16_t>(0, 0) = 900;
  EXPECT_THROW(nyu::remap_labels(raw, nyu::ClassSet::k13), std::invalid_argument);
  const auto& train = nyu::train_indices();
  const auto& test = nyu::test_indices();
  EXPECT_EQ(train.size(), 795u);
  EXPECT_EQ(test.size(), 654u);
  std::set<int> all(train.begin(), train.end());
  all.insert(test.begin(), test.end());
  EXPECT_EQ(all.size(), 1449u);
  EXPECT_EQ(*all.begin(), 0);
  EXPECT_EQ(*all.rbegin(), 1448);
}

TEST(NyuLabeled, Frame1407CropConventionAndClasses) {
  REQUIRE_SHARED_DATA(data);
  const auto full = io::read_labels((data / "nyu_labeled_1407/label13_full640x480.png").string());
  const auto crop = io::read_labels((data / "nyu_labeled_1407/label13_crop_derived.png").string());
  ASSERT_EQ(full.size(), cv::Size(640, 480));
  EXPECT_EQ(cv::countNonZero(full(cv::Rect(41, 46, 560, 425)) != crop), 0);
  double hi;
  cv::minMaxLoc(full, nullptr, &hi);
  EXPECT_LE(hi, 13);
  const auto rgb = io::read_color((data / "nyu_labeled_1407/rgb_crop560x425.png").string());
  EXPECT_EQ(rgb.size(), crop.size());
}

TEST(NyuLabeled, ReadsTheOfficialHdf5Layout) {
  const auto path = (fs::temp_directory_path() / "mvcnet_nyu_labeled_test.mat").string();
  write_labeled_file(path, 3, 7, 5, [](const char* cell, int n) {
    return std::string(cell) + "_" + std::to_string(n);
  });
  nyu::LabeledFile file(path);
  EXPECT_EQ(file.size(), 3);
  EXPECT_EQ(file.width(), 7);
  EXPECT_EQ(file.height(), 5);
  const auto f = file.frame(2);
  ASSERT_EQ(f.rgb.size(), cv::Size(7, 5));
  // Pixel (row y=4, column x=6) of frame 2: R = 20 + 18 + 4 + 0, G + 50, B + 100 (BGR).
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(4, 6), cv::Vec3b(142, 92, 42));
  EXPECT_FLOAT_EQ(f.depth.at<float>(4, 6), 1.0f + 0.6f + 0.04f + 2);
  EXPECT_EQ(f.labels.at<uint16_t>(4, 6), (6 * 5 + 4 + 2) % 895);
  EXPECT_EQ(f.raw_rgb, "rawRgbFilenames_2");
  EXPECT_EQ(f.scene, "scenes_2");
  EXPECT_THROW(file.frame(3), std::out_of_range);
  const auto junk = (fs::temp_directory_path() / "mvcnet_not_hdf5.mat").string();
  std::ofstream(junk) << "MATLAB 5.0 MAT-file";
  try {
    nyu::LabeledFile bad(junk);
    ADD_FAILURE() << "accepted a v5 .mat";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("HDF5"), std::string::npos);
  }
  fs::remove(path);
  fs::remove(junk);
}

}  // namespace
}  // namespace mvcnet::test
