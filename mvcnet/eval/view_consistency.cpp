#include "mvcnet/eval/view_consistency.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "mvcnet/config/yaml_file.h"
#include "mvcnet/data/image_tensor.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/sequence_file.h"

namespace mvcnet::eval {
namespace {

namespace fs = std::filesystem;

bool valid_depth(float d) { return d > 0 && std::isfinite(d); }

void expect_same_size(const cv::Mat& image, const cv::Mat& like, const std::string& what) {
  if (image.size() != like.size())
    throw std::invalid_argument("label_agreement: " + what + " is " + std::to_string(image.cols) +
                                "x" + std::to_string(image.rows) + ", the keyframe labels " +
                                std::to_string(like.cols) + "x" + std::to_string(like.rows));
}

// A depth image of the sequence at the predictions' size, as the network saw it
// (data::SequenceDataset: nearest neighbour).
cv::Mat depth_at(const io::Sequence& s, const std::string& relative, const cv::Size& size) {
  const std::string path = s.path(relative);
  cv::Mat d = io::read_depth(path, s.depth_scale);
  io::expect_size(d, int(s.camera.width), int(s.camera.height), path);
  return data::resize_nearest(d, size.width, size.height);
}

// Frame index <- views/<name>/<index>.png.
int frame_index(const fs::path& file, const io::Sequence& s, const std::string& sequence_file) {
  const std::string stem = file.stem().string();
  size_t used = 0;
  int j = -1;
  try {
    j = std::stoi(stem, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != stem.size() || j < 0 || j >= int(s.frames.size()))
    throw std::runtime_error(file.string() + ": not named after a frame of " + sequence_file +
                             " (0.." + std::to_string(int(s.frames.size()) - 1) + ".png)");
  return j;
}

}  // namespace

Agreement label_agreement(const cv::Mat& key_labels, const cv::Mat& key_depth,
                          const cv::Mat& view_labels, const cv::Mat& view_depth,
                          const geometry::Pinhole& camera, const Eigen::Matrix4d& T_key_view,
                          double occlusion_tol) {
  if (key_labels.type() != CV_8U || view_labels.type() != CV_8U || key_depth.type() != CV_32F ||
      view_depth.type() != CV_32F)
    throw std::invalid_argument("label_agreement: labels must be CV_8U and depths CV_32F");
  expect_same_size(key_depth, key_labels, "the keyframe depth");
  expect_same_size(view_labels, key_labels, "the view's labels");
  expect_same_size(view_depth, key_labels, "the view's depth");
  if (camera.width != key_labels.cols || camera.height != key_labels.rows)
    throw std::invalid_argument("label_agreement: the camera is not of the images' size");
  const Eigen::Matrix4d T_view_key = geometry::rigid_inverse(T_key_view);
  const Eigen::Matrix3d R = T_view_key.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T_view_key.topRightCorner<3, 1>();
  const int W = key_labels.cols, H = key_labels.rows;
  Agreement a;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const float d = key_depth.at<float>(v, u);
      if (!valid_depth(d)) continue;
      const Eigen::Vector3d X((u - camera.cx) / camera.fx * d, (v - camera.cy) / camera.fy * d, d);
      const Eigen::Vector3d Y = R * X + t;
      if (!(Y.z() > 0)) continue;
      const double x = camera.fx * Y.x() / Y.z() + camera.cx,
                   y = camera.fy * Y.y() / Y.z() + camera.cy;
      const long ui = std::lround(x), vi = std::lround(y);
      if (ui < 0 || vi < 0 || ui >= W || vi >= H) continue;
      const float dv = view_depth.at<float>(int(vi), int(ui));
      if (!valid_depth(dv) || std::abs(Y.z() - dv) > occlusion_tol * dv) continue;
      ++a.compared;
      a.agree += key_labels.at<uint8_t>(v, u) == view_labels.at<uint8_t>(int(vi), int(ui));
    }
  return a;
}

std::map<std::string, std::string> fused_sequence_files(const std::string& pred) {
  const fs::path summary = fs::path(pred) / "summary.json";
  std::map<std::string, std::string> files;
  if (!fs::is_regular_file(summary)) return files;
  YAML::Node s;
  try {
    s = config::load_yaml_file(summary);  // JSON is YAML
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(summary.string() + ": not readable (" + e.what() + ")");
  }
  if (const auto f = s["sequence_files"]) {
    if (!f.IsMap())
      throw std::runtime_error(summary.string() + ": 'sequence_files' must map names to files");
    for (const auto& kv : f) files[kv.first.as<std::string>()] = kv.second.as<std::string>();
  }
  return files;
}

Consistency multi_view_consistency(const ConsistencyOptions& o) {
  const fs::path views_dir = fs::path(o.pred) / "views";
  std::vector<fs::path> keyframes;
  if (fs::is_directory(views_dir))
    for (const auto& e : fs::directory_iterator(views_dir))
      if (e.is_directory()) keyframes.push_back(e.path());
  std::sort(keyframes.begin(), keyframes.end());
  if (keyframes.empty())
    throw std::runtime_error(views_dir.string() +
                             ": no views' predictions (mvcnet-fuse writes them with --views > 0)");
  Consistency c;
  c.occlusion_tol = o.occlusion_tol;
  double single_sum = 0, fused_sum = 0;
  io::Progress progress("consistency", int64_t(keyframes.size()), "keyframes", o.progress);
  for (const auto& dir : keyframes) {
    const std::string name = dir.filename().string();
    const auto seq_file = o.sequence_files.find(name);
    if (seq_file == o.sequence_files.end())
      throw std::runtime_error(dir.string() + ": no sequence file for keyframe '" + name +
                               "' (pass mvcnet-eval --sequences with the fused sequences)");
    const io::Sequence s = io::read_sequence(seq_file->second, /*check_files=*/false);
    const auto label_file = [&](const char* set) {
      return (fs::path(o.pred) / set / (name + ".png")).string();
    };
    const cv::Mat single = io::read_labels(label_file("single"));
    const cv::Mat fused = io::read_labels(label_file("fused"));
    io::expect_size(fused, single.cols, single.rows, label_file("fused"));
    const geometry::Pinhole camera = s.camera.resized(single.cols, single.rows);
    const cv::Mat kd = depth_at(s, s.keyframe_depth, single.size());
    std::vector<fs::path> views;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().extension() == ".png") views.push_back(e.path());
    std::sort(views.begin(), views.end());
    for (const auto& file : views) {
      const int j = frame_index(file, s, seq_file->second);
      const cv::Mat labels = io::read_labels(file.string());
      io::expect_size(labels, single.cols, single.rows, file.string());
      const cv::Mat vd = depth_at(s, s.frames[size_t(j)].depth, single.size());
      const auto& T = s.frames[size_t(j)].T_key_frame;
      const Agreement as = label_agreement(single, kd, labels, vd, camera, T, o.occlusion_tol);
      if (as.compared == 0) continue;
      const Agreement af = label_agreement(fused, kd, labels, vd, camera, T, o.occlusion_tol);
      single_sum += double(as.agree) / double(as.compared);
      fused_sum += double(af.agree) / double(af.compared);
      c.pixels += as.compared;
      ++c.views;
    }
    ++c.keyframes;
    progress.advance();
  }
  progress.finish();
  if (c.views == 0)
    throw std::runtime_error(views_dir.string() +
                             ": no view sees any keyframe pixel (poses or depths are wrong?)");
  c.single = single_sum / double(c.views);
  c.fused = fused_sum / double(c.views);
  return c;
}

}  // namespace mvcnet::eval
