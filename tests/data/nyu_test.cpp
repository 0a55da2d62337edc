#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include "../common/test_failures.h"
#include "mvcnet/data/nyu/class_maps.h"
#include "mvcnet/data/nyu/nyu_labeled.h"
#include "mvcnet/data/nyu/nyu_raw.h"
#include "mvcnet/data/nyu/prepare.h"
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

// An independent parse of the class tables: tab-separated fields, '#' comments, one
// header line; every row's fields as written.
std::vector<std::vector<std::string>> read_tsv(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<std::vector<std::string>> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    size_t start = 0;
    for (size_t tab; (tab = line.find('\t', start)) != std::string::npos; start = tab + 1)
      fields.push_back(line.substr(start, tab - start));
    fields.push_back(line.substr(start));
    if (header)
      header = false;
    else
      rows.push_back(fields);
  }
  return rows;
}

std::vector<int> read_ints(const fs::path& path) {
  std::ifstream in(path);
  std::vector<int> v;
  for (int i; in >> i;) v.push_back(i);
  return v;
}

fs::path table_dir() { return fs::path(MVCNET_SOURCE_DIR) / "third_party" / "nyu"; }

// The project's tables (label_map, class_names, remap_labels) against every row of the
// 894 -> 40 -> 13 table: "id894 name894 id40 name40 id13 name13".
void expect_tables_match(const std::vector<std::vector<std::string>>& rows) {
  const auto& to13 = nyu::label_map(nyu::ClassSet::k13);
  const auto& to40 = nyu::label_map(nyu::ClassSet::k40);
  const auto& names13 = nyu::class_names(nyu::ClassSet::k13);
  const auto& names40 = nyu::class_names(nyu::ClassSet::k40);
  ASSERT_EQ(to13.size(), 895u);
  ASSERT_EQ(to40.size(), 895u);
  ASSERT_EQ(names13.size(), 13u);
  ASSERT_EQ(names40.size(), 40u);
  EXPECT_EQ(rows.size(), 894u);
  // remap_labels over an image of every raw id 0..894.
  cv::Mat raw(1, 895, CV_16U);
  for (int i = 0; i < 895; ++i) raw.at<uint16_t>(0, i) = uint16_t(i);
  const cv::Mat m13 = nyu::remap_labels(raw, nyu::ClassSet::k13);
  const cv::Mat m40 = nyu::remap_labels(raw, nyu::ClassSet::k40);
  EXPECT_EQ(m13.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(m40.at<uint8_t>(0, 0), 0);
  std::set<int> seen;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 6u);
    const int id = std::stoi(r[0]), id40 = std::stoi(r[2]), id13 = std::stoi(r[4]);
    ASSERT_TRUE(id >= 1 && id <= 894 && id40 >= 1 && id40 <= 40 && id13 >= 1 && id13 <= 13)
        << "row " << id;
    EXPECT_TRUE(seen.insert(id).second) << "row " << id << " twice";
    EXPECT_EQ(to40[size_t(id)], id40) << "row " << id << " (" << r[1] << ")";
    EXPECT_EQ(to13[size_t(id)], id13) << "row " << id << " (" << r[1] << ")";
    EXPECT_EQ(m40.at<uint8_t>(0, id), id40) << "row " << id;
    EXPECT_EQ(m13.at<uint8_t>(0, id), id13) << "row " << id;
    EXPECT_EQ(names40[size_t(id40 - 1)], r[3]) << "row " << id;
    EXPECT_EQ(names13[size_t(id13 - 1)], r[5]) << "row " << id;
  }
}

TEST(NyuClassMaps, EveryTableRowAgreesWithAnIndependentParse) {
  const auto rows = read_tsv(table_dir() / "nyu894_to_40_to_13.tsv");
  expect_tables_match(rows);
  // The check can fail: one row changed is named.
  auto wrong = rows;
  wrong[2][4] = wrong[2][4] == "6" ? "7" : "6";  // id894 3, cabinet
  const auto failures = failures_of([&] { expect_tables_match(wrong); });
  ASSERT_FALSE(failures.empty());
  EXPECT_NE(failures[0].find("row 3 (cabinet)"), std::string::npos) << failures[0];
  // The 40 -> 13 table: every row's names, and the 894 table is its composition.
  const auto rows40 = read_tsv(table_dir() / "nyu40_to_13.tsv");
  ASSERT_EQ(rows40.size(), 40u);
  std::vector<int> map40(41, 0);
  for (const auto& r : rows40) {
    ASSERT_EQ(r.size(), 4u);
    const int id40 = std::stoi(r[0]), id13 = std::stoi(r[2]);
    ASSERT_TRUE(id40 >= 1 && id40 <= 40 && id13 >= 1 && id13 <= 13) << r[0];
    map40[size_t(id40)] = id13;
    EXPECT_EQ(nyu::class_names(nyu::ClassSet::k40)[size_t(id40 - 1)], r[1]) << "40-row " << id40;
    EXPECT_EQ(nyu::class_names(nyu::ClassSet::k13)[size_t(id13 - 1)], r[3]) << "40-row " << id40;
  }
  const auto& to13 = nyu::label_map(nyu::ClassSet::k13);
  const auto& to40 = nyu::label_map(nyu::ClassSet::k40);
  for (int id = 1; id <= 894; ++id)
    EXPECT_EQ(to13[size_t(id)], map40[to40[size_t(id)]]) << "raw id " << id;
  // 8-bit label images go through the same table.
  cv::Mat raw8(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i) raw8.at<uint8_t>(0, i) = uint8_t(i);
  const cv::Mat m8 = nyu::remap_labels(raw8, nyu::ClassSet::k13);
  for (int i = 0; i < 256; ++i) EXPECT_EQ(m8.at<uint8_t>(0, i), to13[size_t(i)]) << i;
  cv::Mat bad(1, 1, CV_16U, cv::Scalar(895));
  EXPECT_THROW(nyu::remap_labels(bad, nyu::ClassSet::k13), std::invalid_argument);
  // The official split, index by index (the files are 1-based).
  const auto train = read_ints(table_dir() / "train_indices_1based.txt");
  const auto test = read_ints(table_dir() / "test_indices_1based.txt");
  ASSERT_EQ(train.size(), 795u);
  ASSERT_EQ(test.size(), 654u);
  ASSERT_EQ(nyu::train_indices().size(), train.size());
  ASSERT_EQ(nyu::test_indices().size(), test.size());
  for (size_t i = 0; i < train.size(); ++i) EXPECT_EQ(nyu::train_indices()[i], train[i] - 1) << i;
  for (size_t i = 0; i < test.size(); ++i) EXPECT_EQ(nyu::test_indices()[i], test[i] - 1) << i;
  std::set<int> all(train.begin(), train.end());
  all.insert(test.begin(), test.end());
  EXPECT_EQ(all.size(), 1449u);
  EXPECT_EQ(*all.begin(), 1);
  EXPECT_EQ(*all.rbegin(), 1449);
  // The compiled tables came from the shared data's copies (third_party/nyu/README.md).
  const fs::path data = shared_data();
  if (!data.empty()) {
    EXPECT_EQ(read_tsv(data / "nyu_meta/nyu894_to_40_to_13.tsv"), rows);
    EXPECT_EQ(read_tsv(data / "nyu_meta/nyu40_to_13.tsv"), rows40);
    EXPECT_EQ(read_ints(data / "nyu_meta/train_indices_1based.txt"), train);
    EXPECT_EQ(read_ints(data / "nyu_meta/test_indices_1based.txt"), test);
  }
}

// Labeled frame 1407 through the project's pipeline: its real 13-class labels (as raw
// 894-class ids, a different id for neighbouring pixels of a class) and its colour and
// depth crops written into a labeled file in the official layout, read by LabeledFile and
// written out by prepare_nyu. The output must be the full 640 x 480 label image, and its
// crop at x 41..600, y 46..470 the independently derived crop file (the rcnn-depth crop
// convention, full[46:471, 41:601]), with the colour and depth crops in the same place.
TEST(NyuLabeled, Frame1407ThroughTheReaderAndPrepareKeepsTheCropConvention) {
  REQUIRE_SHARED_DATA(data);
  const fs::path dir = data / "nyu_labeled_1407";
  const cv::Mat full = cv::imread((dir / "label13_full640x480.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat crop =
      cv::imread((dir / "label13_crop_derived.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat rgb_crop = cv::imread((dir / "rgb_crop560x425.png").string(), cv::IMREAD_COLOR);
  const cv::Mat depth_crop =
      cv::imread((dir / "depth_filled_crop.png").string(), cv::IMREAD_UNCHANGED);  // mm
  ASSERT_EQ(full.size(), cv::Size(640, 480));
  ASSERT_EQ(full.type(), CV_8U);
  const cv::Rect rect(41, 46, 560, 425);
  ASSERT_EQ(crop.size(), rect.size());
  ASSERT_EQ(rgb_crop.size(), rect.size());
  ASSERT_EQ(depth_crop.size(), rect.size());
  ASSERT_EQ(depth_crop.type(), CV_16U);
  // Raw ids of each 13-class label, from the independent parse.
  std::vector<std::vector<uint16_t>> ids(14);
  for (const auto& r : read_tsv(table_dir() / "nyu894_to_40_to_13.tsv"))
    ids[size_t(std::stoi(r[4]))].push_back(uint16_t(std::stoi(r[0])));
  LabeledFrameData frame{cv::Mat(480, 640, CV_8UC3, cv::Scalar(7, 8, 9)),
                         cv::Mat(480, 640, CV_32F, cv::Scalar(0)), cv::Mat(480, 640, CV_16U)};
  std::set<int> classes;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const int c = full.at<uint8_t>(y, x);
      ASSERT_LE(c, 13);
      classes.insert(c);
      frame.labels.at<uint16_t>(y, x) =
          c == 0 ? 0 : ids[size_t(c)][size_t(x + 3 * y) % ids[size_t(c)].size()];
    }
  EXPECT_GE(classes.size(), 5u);  // a real room: several classes
  rgb_crop.copyTo(frame.bgr(rect));
  depth_crop.convertTo(frame.depth(rect), CV_32F, 1e-3);
  const fs::path base =
      fs::temp_directory_path() / ("mvcnet_nyu_1407_" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base / "raw");
  const std::string t = "1300000000.500000";
  write_labeled_frames((base / "labeled.mat").string(), {frame}, [&](const char* cell, int) {
    if (std::string(cell) == "scenes") return std::string("frame_1407");
    return std::string("frame_1407/") + (cell[3] == 'R' ? "r-" : "d-") + t + "-1." +
           (cell[3] == 'R' ? "ppm" : "pgm");
  });
  nyu::PrepareOptions o;
  o.labeled = (base / "labeled.mat").string();
  o.raw = (base / "raw").string();
  o.out = (base / "out").string();
  o.progress = false;
  const auto s = nyu::prepare_nyu(o);
  EXPECT_EQ(s.keyframes, 1);
  const fs::path scene = base / "out/frame_1407";
  const cv::Mat labels = io::read_labels((scene / "label" / (t + ".png")).string());
  const cv::Mat rgb = io::read_color((scene / "rgb" / (t + ".png")).string());
  const cv::Mat depth = io::read_depth((scene / "depth" / (t + ".png")).string(), 5000);
  ASSERT_EQ(labels.size(), cv::Size(640, 480));
  ASSERT_EQ(rgb.size(), cv::Size(640, 480));
  ASSERT_EQ(depth.size(), cv::Size(640, 480));
  EXPECT_EQ(cv::countNonZero(labels != full), 0);
  EXPECT_EQ(cv::countNonZero(labels(rect) != crop), 0);
  // The check can fail: the crop one pixel off is not the derived file.
  EXPECT_GT(cv::countNonZero(labels(rect + cv::Point(1, 0)) != crop), 1000);
  EXPECT_GT(cv::countNonZero(labels(rect + cv::Point(0, 1)) != crop), 1000);
  cv::Mat diff;
  cv::absdiff(rgb(rect), rgb_crop, diff);
  EXPECT_EQ(cv::countNonZero(diff.reshape(1) != 0), 0);
  double worst = 0;
  for (int y = 0; y < rect.height; ++y)
    for (int x = 0; x < rect.width; ++x)
      worst = std::max(worst, std::abs(double(depth(rect).at<float>(y, x)) -
                                       1e-3 * depth_crop.at<uint16_t>(y, x)));
  EXPECT_LE(worst, 0.5 / 5000 + 1e-6);  // the output's depth unit is 1/5000 m
  fs::remove_all(base);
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
