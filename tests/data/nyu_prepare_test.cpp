#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mvcnet/data/nyu/class_maps.h"
#include "mvcnet/data/nyu/prepare.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/image_io.h"
#include "nyu_fixtures.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

TEST(NyuPrepare, LabeledAndRawDownloadsBecomeFramesAndKeyframeLists) {
  const fs::path base = fs::temp_directory_path() / "mvcnet_prepare_nyu_test";
  fs::remove_all(base);
  fs::create_directories(base / "raw" / "bedroom_0001");
  // Two labelled frames: one in bedroom_0001 (raw scene present), one in kitchen_0002 (absent).
  const double times[3] = {1294439283.100000, 1294439283.133333, 1294439283.166666};
  write_labeled_file((base / "labeled.mat").string(), 2, 640, 480, [&](const char* cell, int n) {
    const std::string scene = n == 0 ? "bedroom_0001" : "kitchen_0002";
    char name[96];
    if (std::string(cell) == "scenes") return scene;
    std::snprintf(name, sizeof name, "%s/%c-%.6f-%d.%s", scene.c_str(), cell[3] == 'R' ? 'r' : 'd',
                  times[1], 7, cell[3] == 'R' ? "ppm" : "pgm");
    return std::string(name);
  });
  for (int k = 0; k < 3; ++k) {
    char rgb[64], depth[64];
    std::snprintf(rgb, sizeof rgb, "r-%.6f-%d.ppm", times[k], k + 6);
    std::snprintf(depth, sizeof depth, "d-%.6f-%d.pgm", times[k] + 0.004, k + 6);
    write_raw_color((base / "raw/bedroom_0001" / rgb).string(), 640, 480, 100);
    write_raw_depth((base / "raw/bedroom_0001" / depth).string(), 640, 480,
                    900);  // 351.3 / 192.5 = 1.825 m
  }
  // The middle raw colour frame (number 7) is the one the labelled frames name.

  data::nyu::PrepareOptions o;
  o.labeled = (base / "labeled.mat").string();
  o.raw = (base / "raw").string();
  o.out = (base / "out").string();
  o.radius = 5;
  o.progress = false;
  const auto s = data::nyu::prepare_nyu(o);
  EXPECT_EQ(s.keyframes, 2);
  EXPECT_EQ(s.raw_frames, 2);  // the two raw neighbours of the bedroom keyframe
  EXPECT_EQ(s.missing_raw_scenes, 1);

  const auto d = data::read_tum_dataset((base / "out/bedroom_0001").string());
  EXPECT_EQ(d.intrinsics_source, "camera.yaml");
  ASSERT_EQ(d.frames.size(), 3u);
  const auto labels = io::read_labels(
      (base / "out/bedroom_0001/label" / (fs::path(d.frames[1].rgb).stem().string() + ".png"))
          .string());
  const auto& lut = data::nyu::label_map(data::nyu::ClassSet::k13);
  EXPECT_EQ(labels.at<uint8_t>(4, 6),
            lut[(6 * 480 + 4) % 895]);  // labels remapped through the table
  const auto raw_depth =
      io::read_depth((fs::path(d.dir) / d.frames[0].depth).string(), d.depth_scale);
  EXPECT_NEAR(cv::mean(raw_depth, raw_depth > 0)[0], 351.3 / (1092.5 - 900), 0.01);
  std::ifstream keys(base / "out/bedroom_0001/keyframes.txt");
  std::string header, line;
  std::getline(keys, header);
  std::getline(keys, line);
  EXPECT_NE(line.find(" 0 test"), std::string::npos)
      << line;  // labelled frame 1 (1-based) is a test frame
  EXPECT_TRUE(fs::exists(base / "out/kitchen_0002/keyframes.txt"));
  EXPECT_TRUE(fs::exists(base / "out/splits.yaml"));
  fs::remove_all(base);
}

}  // namespace
}  // namespace mvcnet::test
