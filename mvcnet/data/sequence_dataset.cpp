#include "mvcnet/data/sequence_dataset.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "mvcnet/data/image_tensor.h"
#include "mvcnet/io/image_io.h"

namespace mvcnet::data {
namespace fs = std::filesystem;

std::vector<std::string> SequenceDataset::find_sequence_files(
    const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const auto& in : inputs) {
    if (fs::is_regular_file(in)) {
      files.push_back(in);
      continue;
    }
    if (!fs::is_directory(in))
      throw std::runtime_error(in + ": neither a sequence file nor a folder");
    for (const auto& e : fs::recursive_directory_iterator(in))
      if (e.is_regular_file() && e.path().extension() == ".yaml" &&
          e.path().parent_path().filename() == "sequences")
        files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

SequenceDataset::SequenceDataset(std::vector<std::string> files, int64_t width, int64_t height)
    : files_(std::move(files)), width_(width), height_(height) {
  if (width < 1 || height < 1)
    throw std::invalid_argument("SequenceDataset: the resolution must be positive");
  for (const auto& f : files_) sequences_.push_back(io::read_sequence(f));
}

View SequenceDataset::load(const io::Sequence& s, const std::string& rgb_path,
                           const std::string& depth_path, const std::string* labels_path,
                           const std::string& field) const {
  const int W = int(s.camera.width), H = int(s.camera.height);
  auto read = [&](const std::string& rel, const std::string& what, int kind) {
    const std::string p = s.path(rel);
    try {
      cv::Mat m = kind == 0   ? io::read_color(p)
                  : kind == 1 ? io::read_depth(p, s.depth_scale)
                              : io::read_labels(p);
      io::expect_size(m, W, H, p);
      return m;
    } catch (const std::runtime_error& e) {
      throw std::runtime_error("sequence field '" + field + "." + what + "': " + e.what());
    }
  };
  View v;
  v.rgb = rgb_tensor(resize_color(read(rgb_path, "rgb", 0), int(width_), int(height_)));
  v.depth = depth_tensor(resize_nearest(read(depth_path, "depth", 1), int(width_), int(height_)));
  if (labels_path)
    v.labels =
        label_tensor(resize_nearest(read(*labels_path, "labels", 2), int(width_), int(height_)));
  const auto c = s.camera.resized(width_, height_);
  v.K =
      torch::tensor({c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0}, torch::kFloat).view({3, 3});
  return v;
}

View SequenceDataset::keyframe(int64_t i, bool need_labels) const {
  const auto& s = sequence(i);
  if (s.keyframe_labels.empty()) {
    if (need_labels)
      throw std::runtime_error(
          file(i) + ": field 'keyframe.labels' is empty: the keyframe has no labels to train on");
    return load(s, s.keyframe_rgb, s.keyframe_depth, nullptr, "keyframe");
  }
  return load(s, s.keyframe_rgb, s.keyframe_depth, &s.keyframe_labels, "keyframe");
}

View SequenceDataset::frame(int64_t i, int64_t j) const {
  const auto& s = sequence(i);
  const auto& f = s.frames.at(j);
  return load(s, f.rgb, f.depth, nullptr, "frames[" + std::to_string(j) + "]");
}

}  // namespace mvcnet::data
