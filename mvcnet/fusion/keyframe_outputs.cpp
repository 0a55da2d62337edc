#include "mvcnet/fusion/keyframe_outputs.h"

#include <filesystem>

#include "mvcnet/data/image_tensor.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/npy.h"
#include "mvcnet/io/palette.h"

namespace mvcnet::fusion {
namespace {
namespace fs = std::filesystem;
}

void create_output_folders(const std::string& out, bool probabilities) {
  for (const char* sub : {"single", "fused", "color", "gt", "views"})
    fs::create_directories(fs::path(out) / sub);
  if (probabilities) fs::create_directories(fs::path(out) / "probabilities" / "single");
}

void write_keyframe_outputs(const std::string& out_dir, const std::string& name,
                            const at::Tensor& single_scores, const at::Tensor& fused_scores,
                            const at::Tensor& labels, bool probabilities) {
  const fs::path out(out_dir);
  const cv::Mat single = data::label_image(single_scores[0].argmax(0) + 1);
  const cv::Mat fused = data::label_image(fused_scores[0].argmax(0) + 1);
  io::write_png((out / "single" / (name + ".png")).string(), single);
  io::write_png((out / "fused" / (name + ".png")).string(), fused);
  io::write_png((out / "color" / (name + "_single.png")).string(), io::colorize_labels(single));
  io::write_png((out / "color" / (name + "_fused.png")).string(), io::colorize_labels(fused));
  if (labels.defined()) {
    const cv::Mat gt = data::label_image(labels);
    io::write_png((out / "gt" / (name + ".png")).string(), gt);
    io::write_png((out / "color" / (name + "_gt.png")).string(), io::colorize_labels(gt));
  }
  if (probabilities) {
    io::write_npy((out / "probabilities" / (name + ".npy")).string(), fused_scores[0].softmax(0));
    io::write_npy((out / "probabilities" / "single" / (name + ".npy")).string(),
                  single_scores[0].softmax(0));
  }
}

void write_view_labels(const std::string& out, const std::string& name, const at::Tensor& scores,
                       const std::vector<int>& frames) {
  const fs::path dir = fs::path(out) / "views" / name;
  fs::create_directories(dir);
  const at::Tensor labels = scores.argmax(1) + 1;
  for (size_t k = 0; k < frames.size(); ++k)
    io::write_png((dir / (std::to_string(frames[k]) + ".png")).string(),
                  data::label_image(labels[int64_t(k)]));
}

}  // namespace mvcnet::fusion
