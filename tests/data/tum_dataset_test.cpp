#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/image_io.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

// ../shared/data beside the clone (CI has it; a user's own clone may not).
fs::path shared_data() {
  for (fs::path p : {fs::path(MVCNET_SOURCE_DIR) / ".." / "shared" / "data"})
    if (fs::is_directory(p)) return fs::canonical(p);
  return {};
}

#define REQUIRE_SHARED_DATA(dir)                                             \
  const fs::path dir = shared_data();                                        \
  if (dir.empty())                                                           \
  GTEST_SKIP() << "../shared/data is not beside this clone: real-data test " \
                  "skipped"

TEST(TumDataset, Freiburg1DeskNineFramesWithGroundTruth) {
  REQUIRE_SHARED_DATA(data);
  const auto d = data::read_tum_dataset((data / "tum_fr1_desk_9").string());
  EXPECT_EQ(d.intrinsics_source, "fr1");
  EXPECT_DOUBLE_EQ(d.camera.fx, 517.3);
  ASSERT_EQ(d.frames.size(), 9u);
  for (const auto& f : d.frames) {
    EXPECT_LE(std::abs(f.rgb_time - f.depth_time), 0.02);
    ASSERT_TRUE(f.T_world_cam.has_value());
    const auto rgb = io::read_color((fs::path(d.dir) / f.rgb).string());
    const auto depth = io::read_depth((fs::path(d.dir) / f.depth).string(), d.depth_scale);
    io::expect_size(rgb, 640, 480, f.rgb);
    double max_depth;
    cv::minMaxLoc(depth, nullptr, &max_depth);
    EXPECT_GT(max_depth, 0.5);
    EXPECT_LT(max_depth, 10.0);
  }
  // Consecutive frames of a hand-held camera at 30 Hz move by centimetres.
  const double step =
      (d.frames[1].T_world_cam->translation() - d.frames[0].T_world_cam->translation()).norm();
  EXPECT_GT(step, 1e-4);
  EXPECT_LT(step, 0.1);
}

TEST(TumDataset, Freiburg1RpyAssociatesSixtyFrames) {
  REQUIRE_SHARED_DATA(data);
  const auto d = data::read_tum_dataset((data / "tum_fr1_rpy_400").string());
  EXPECT_EQ(d.intrinsics_source, "fr1");
  EXPECT_GE(d.frames.size(), 55u);
  EXPECT_LE(d.frames.size(), 60u);
  for (size_t i = 1; i < d.frames.size(); ++i)
    EXPECT_GT(d.frames[i].rgb_time, d.frames[i - 1].rgb_time);
}

// The samples' association files were written by the TUM tools' associate.py.
TEST(TumDataset, AssociatesOneToOneLikeTheBenchmarkTool) {
  REQUIRE_SHARED_DATA(data);
  for (const auto& [name, file] : {std::pair{"tum_fr1_rpy_400", "associations.txt"},
                                   std::pair{"tum_fr1_desk_9", "associate.txt"}}) {
    SCOPED_TRACE(name);
    const auto d = data::read_tum_dataset((data / name).string());
    std::ifstream f(data / name / file);
    std::vector<std::pair<std::string, std::string>> expected;
    std::string t0, rgb, t1, depth;
    while (f >> t0 >> rgb >> t1 >> depth) expected.emplace_back(rgb, depth);
    ASSERT_EQ(d.frames.size(), expected.size());
    for (size_t i = 0; i < expected.size(); ++i) {
      EXPECT_EQ(d.frames[i].rgb, expected[i].first);
      EXPECT_EQ(d.frames[i].depth, expected[i].second);
    }
  }
}

TEST(TumDataset, ListsTrajectoriesIntrinsicsAndErrors) {
  const auto dir = fs::temp_directory_path() / "mvcnet_tum_test" / "rgbd_dataset_freiburg3_x";
  fs::remove_all(dir.parent_path());
  fs::create_directories(dir);
  std::ofstream(dir / "rgb.txt") << "# comment\n1.00 rgb/1.png\n1.10 rgb/2.png\n1.50 rgb/3.png\n";
  std::ofstream(dir / "depth.txt") << "1.01 depth/1.png\n1.115 depth/2.png\n1.60 depth/3.png\n";
  std::ofstream(dir / "groundtruth.txt")
      << "1.005 1 2 3 0 0 0 1\n1.105 1 2 3.5 0 0 0.7071068 0.7071068\n";
  const auto d = data::read_tum_dataset(dir.string());
  EXPECT_EQ(d.intrinsics_source, "fr3");
  ASSERT_EQ(d.frames.size(), 2u);  // 1.50 has no depth within 0.02 s
  EXPECT_EQ(d.frames[1].depth, "depth/2.png");
  // One to one, closest pairs first: x is the nearest depth of both a and b, and goes to
  // b (4 ms); a's other candidate, y (19 ms), went to c (12 ms) before, so a is dropped.
  const auto pairs = data::associate({{1.000, "a"}, {1.010, "b"}, {1.031, "c"}},
                                     {{1.006, "x"}, {1.019, "y"}, {1.5, "z"}}, 0.02);
  const std::vector<std::pair<size_t, size_t>> expected{{1, 0}, {2, 1}};
  EXPECT_EQ(pairs, expected);

  EXPECT_NEAR(d.frames[1].T_world_cam->translation().z(), 3.5, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(d.frames[1].T_world_cam->rotation()).angle(), M_PI / 2, 1e-6);
  // Trajectory round trip.
  const auto path = (dir / "out.txt").string();
  data::write_tum_trajectory(path, data::read_tum_trajectory((dir / "groundtruth.txt").string()));
  const auto back = data::read_tum_trajectory(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_TRUE(back[1].second.isApprox(*d.frames[1].T_world_cam, 1e-7));
  // camera.yaml wins over the folder name.
  std::ofstream(dir / "camera.yaml")
      << "fx: 100\nfy: 101\ncx: 50\ncy: 40\nwidth: 100\nheight: 80\ndepth_scale: 1000\n";
  const auto d2 = data::read_tum_dataset(dir.string());
  EXPECT_EQ(d2.intrinsics_source, "camera.yaml");
  EXPECT_DOUBLE_EQ(d2.depth_scale, 1000);
  // Malformed lines name the file and the line.
  std::ofstream(dir / "groundtruth.txt") << "1.0 1 2 3 0 0 0 1\n2.0 1 2 nan 0 0 0 1\n";
  try {
    data::read_tum_trajectory((dir / "groundtruth.txt").string());
    ADD_FAILURE() << "accepted a NaN pose";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("groundtruth.txt:2"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "groundtruth.txt") << "1.0 1 2 3 0 0 0 2\n";
  EXPECT_THROW(data::read_tum_trajectory((dir / "groundtruth.txt").string()), std::runtime_error);
  EXPECT_THROW(data::read_tum_dataset((dir / "nowhere").string()), std::runtime_error);
  // Issue 29: one entry per frame (a repeated timestamp dropped a frame silently), and a
  // camera.yaml that cannot be read is an error, not the name rule's intrinsics.
  auto message = [&] {
    try {
      data::read_tum_dataset(dir.string());
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  std::ofstream(dir / "groundtruth.txt") << "1.005 1 2 3 0 0 0 1\n";
  EXPECT_EQ(message(), "accepted");
  std::ofstream(dir / "rgb.txt") << "1.00 rgb/1.png\n1.10 rgb/2.png\n1.10 rgb/3.png\n";
  EXPECT_NE(message().find("rgb.txt: timestamp 1.100000 is listed twice"), std::string::npos)
      << message();
  std::ofstream(dir / "rgb.txt") << "1.00 rgb/1.png\n1.10 rgb/1.png\n";
  EXPECT_NE(message().find("rgb/1.png is listed at two timestamps"), std::string::npos)
      << message();
  std::ofstream(dir / "rgb.txt") << "1.00 rgb/1.png\n1.10 rgb/2.png\n";
  fs::remove(dir / "camera.yaml");
  fs::create_directories(dir / "camera.yaml");
  EXPECT_NE(message().find("camera.yaml: is not a readable file"), std::string::npos) << message();
  fs::remove(dir / "camera.yaml");
  fs::create_symlink(dir / "none.yaml", dir / "camera.yaml");
  EXPECT_NE(message().find("camera.yaml: is not a readable file"), std::string::npos) << message();
  fs::remove_all(dir.parent_path());
}

}  // namespace
}  // namespace mvcnet::test
