#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>

#include "mvcnet/io/image_io.h"
#include "mvcnet/io/sequence_file.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

struct SequenceFolder {
  fs::path dir = fs::temp_directory_path() / "mvcnet_sequence_test";
  io::Sequence seq;
  SequenceFolder() {
    fs::remove_all(dir);
    fs::create_directories(dir / "rgb");
    fs::create_directories(dir / "depth");
    fs::create_directories(dir / "label");
    fs::create_directories(dir / "sequences");
    seq.dataset = "..";
    seq.camera = {50, 51, 15.5, 11.5, 32, 24};
    seq.keyframe_timestamp = 10.0;
    seq.keyframe_rgb = "rgb/10.png";
    seq.keyframe_depth = "depth/10.png";
    seq.keyframe_labels = "label/10.png";
    seq.T_world_key = Eigen::Matrix4d::Identity();
    seq.T_world_key->topRightCorner<3, 1>() = Eigen::Vector3d(1.5, -0.25, 2);
    image("rgb/10.png", cv::Mat(24, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
    image("depth/10.png", cv::Mat(24, 32, CV_16U, cv::Scalar(5000)));
    image("label/10.png", cv::Mat(24, 32, CV_8U, cv::Scalar(4)));
    for (int i : {-1, 1}) {
      io::SequenceFrame f;
      f.timestamp = 10.0 + i / 30.0;
      f.offset = i;
      f.rgb = "rgb/" + std::to_string(i + 20) + ".png";
      f.depth = "depth/" + std::to_string(i + 20) + ".png";
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
      f.T_key_frame.topLeftCorner<3, 3>() = R;
      f.T_key_frame.topRightCorner<3, 1>() = Eigen::Vector3d(0.01 * i, -0.02, 0.003);
      f.quality = {"odometry", 0.8, 0.012, 17};
      seq.frames.push_back(f);
      image(f.rgb, cv::Mat(24, 32, CV_8UC3, cv::Scalar(9, 9, 9)));
      image(f.depth, cv::Mat(24, 32, CV_16U, cv::Scalar(6000)));
    }
  }
  ~SequenceFolder() { fs::remove_all(dir); }
  void image(const std::string& rel, const cv::Mat& m) { cv::imwrite((dir / rel).string(), m); }
  std::string path() const { return (dir / "sequences" / "10.yaml").string(); }
  // Writes the sequence, then replaces `from` by `to` in the file's text.
  std::string edited(const std::string& from, const std::string& to) {
    io::write_sequence(path(), seq);
    std::ifstream in(path());
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from << " not in\n" << text;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    std::ofstream(path()) << text;
    return path();
  }
};

void expect_error(const std::string& path, const std::string& needle) {
  try {
    io::read_sequence(path);
    ADD_FAILURE() << "accepted, expected an error about " << needle;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(SequenceFile, RoundTrip) {
  SequenceFolder f;
  io::write_sequence(f.path(), f.seq);
  const auto s = io::read_sequence(f.path());
  EXPECT_EQ(s.camera.width, 32);
  EXPECT_DOUBLE_EQ(s.camera.fy, 51);
  EXPECT_EQ(s.keyframe_labels, "label/10.png");
  ASSERT_EQ(s.frames.size(), 2u);
  EXPECT_EQ(s.frames[0].offset, -1);
  EXPECT_DOUBLE_EQ(s.frames[1].timestamp, 10.0 + 1 / 30.0);
  EXPECT_TRUE(s.frames[1].T_key_frame.isApprox(f.seq.frames[1].T_key_frame, 1e-15));
  EXPECT_EQ(s.frames[0].quality.source, "odometry");
  EXPECT_EQ(s.frames[0].quality.iterations, 17);
  EXPECT_EQ(s.version, 2);
  ASSERT_TRUE(s.T_world_key.has_value());
  EXPECT_TRUE(s.T_world_key->isApprox(*f.seq.T_world_key, 1e-15));
  EXPECT_TRUE(io::keyframe_world_pose(s, f.path()).isApprox(*f.seq.T_world_key, 1e-15));
  EXPECT_EQ(fs::path(s.path(s.keyframe_rgb)), (f.dir / "rgb/10.png").lexically_normal());
  io::check_sequence_images(s);
}

// Files written before the keyframe world pose existed read as version 1, without it;
// where it is needed the error names the file.
TEST(SequenceFile, VersionOneStillReadsWithoutAWorldPose) {
  SequenceFolder f;
  io::write_sequence(f.path(), f.seq);
  std::ifstream in(f.path());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const auto version = text.find("version: 2"), pose = text.find("\n  T_world_key:");
  ASSERT_NE(version, std::string::npos);
  ASSERT_NE(pose, std::string::npos);
  text.erase(pose, text.find('\n', pose + 1) - pose);
  text.replace(text.find("version: 2"), 10, "version: 1");
  std::ofstream(f.path()) << text;
  const auto s = io::read_sequence(f.path());
  EXPECT_EQ(s.version, 1);
  EXPECT_FALSE(s.T_world_key.has_value());
  ASSERT_EQ(s.frames.size(), 2u);
  EXPECT_TRUE(s.frames[1].T_key_frame.isApprox(f.seq.frames[1].T_key_frame, 1e-15));
  try {
    io::keyframe_world_pose(s, f.path());
    ADD_FAILURE() << "a version 1 file gave a world pose";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(f.path()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("version 1"), std::string::npos) << e.what();
  }
  // Writing needs the pose: nothing is written without it.
  io::Sequence without = f.seq;
  without.T_world_key.reset();
  const auto other = (f.dir / "sequences" / "other.yaml").string();
  EXPECT_THROW(io::write_sequence(other, without), std::runtime_error);
  EXPECT_FALSE(fs::exists(other));
}

TEST(SequenceFile, ValidationErrorsNameTheFileAndTheField) {
  SequenceFolder f;
  expect_error(f.edited("version: 2", "version: 3"), "'version'");
  // Version 2 needs the keyframe's world pose; version 1 has none.
  expect_error(f.edited("T_world_key:", "T_world_ky:"), "keyframe.T_world_ky");
  expect_error(f.edited("version: 2", "version: 1"), "keyframe.T_world_key");
  expect_error(f.edited("T_world_key: [1", "T_world_key: [2"), "keyframe.T_world_key");
  expect_error(f.edited("offset: -1", "offset: -1\n    colour: 3"), "frames[0].colour");
  expect_error(f.edited("depth_scale: 5000", "depth_scal: 5000"), "camera.depth_scal");
  expect_error(f.edited("timestamp: 10\n", "timestamp: ten\n"), "keyframe.timestamp");
  expect_error(f.edited("source: odometry", "source: guess"), "frames[0].quality.source");
  expect_error(
      f.edited("T_key_frame: [",
               "T_key_frame: [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n    old: ["),
      "frames[0].old");
  expect_error(f.edited("T_key_frame: [", "T_key_frame: [.nan, "), "frames[0].T_key_frame");
  // Issue 14, found by the fuzzer: a path that is not UTF-8 did not read back as written
  // (tests/fuzz/corpus/sequence/finding_non_utf8_path.yaml).
  expect_error(f.edited("depth: depth/", "depth: depth/\xff\x01"), "is not UTF-8 text");
  expect_error(f.edited("depth: depth/", "depth: \"depth/\\x01\"\n    #"), "is not UTF-8 text");
  // One entry per frame (issue 29: a frame listed twice was fused twice), and no key twice.
  for (const auto& [change, needle] :
       std::vector<std::pair<std::function<void(io::Sequence&)>, std::string>>{
           {[](io::Sequence& s) { s.frames[1].timestamp = s.frames[0].timestamp; },
            "field 'frames[1].timestamp': repeats frames[0]"},
           {[](io::Sequence& s) { s.frames[1].rgb = s.frames[0].rgb; },
            "field 'frames[1].rgb': repeats frames[0]'s image"},
           {[](io::Sequence& s) { s.frames[0].rgb = s.keyframe_rgb; }, "the keyframe itself"},
           {[](io::Sequence& s) { s.frames[0].timestamp = s.keyframe_timestamp; },
            "the keyframe itself"}}) {
    auto repeated = f.seq;
    change(repeated);
    io::write_sequence(f.path(), repeated);
    expect_error(f.path(), needle);
  }
  expect_error(f.edited("offset: -1", "offset: -1\n    offset: 1"),
               "key 'frames[0].offset' is given twice (lines");
  // Cameras that cannot project, and depth scales that are not one.
  expect_error(f.edited("cx: 15.5", "cx: .nan"), "finite cx");
  expect_error(f.edited("fx: 50", "fx: .inf"), "finite fx");
  expect_error(f.edited("depth_scale: 5000", "depth_scale: .inf"), "camera.depth_scale");
  // A pose that is not a rotation: refused by the reader and by the writer.
  io::write_sequence(f.path(), f.seq);
  {
    std::ifstream in(f.path());
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.rfind("T_key_frame: [");
    text.replace(at, 15, "T_key_frame: [2");
    text.erase(at + 15, text.find(',', at + 15) - (at + 15));
    std::ofstream(f.path()) << text;
  }
  expect_error(f.path(), "frames[1].T_key_frame");
  auto bad = f.seq;
  bad.frames[1].T_key_frame(0, 0) = 2.0;
  EXPECT_THROW(io::write_sequence(f.path(), bad), std::runtime_error);
  bad = f.seq;
  bad.frames[0].depth = "depth/missing.png";
  io::write_sequence(f.path(), bad);
  expect_error(f.path(), "frames[0].depth");
  expect_error((f.dir / "none.yaml").string(), "does not exist");
  std::ofstream(f.path()) << "format: [unclosed";
  expect_error(f.path(), "YAML");
  // Wrong image size: found when the images are checked.
  io::write_sequence(f.path(), f.seq);
  f.image(f.seq.frames[1].rgb, cv::Mat(20, 32, CV_8UC3));
  try {
    io::check_sequence_images(io::read_sequence(f.path()));
    ADD_FAILURE() << "accepted a wrong image size";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("frames[1].rgb"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("32x20"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mvcnet::test
