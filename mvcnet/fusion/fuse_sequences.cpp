#include "mvcnet/fusion/fuse_sequences.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>

#include "mvcnet/data/image_tensor.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/data/splits.h"
#include "mvcnet/fusion/bayesian_fusion.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/npy.h"
#include "mvcnet/io/palette.h"
#include "mvcnet/io/progress.h"

namespace mvcnet::fusion {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

torch::Tensor pose_tensor(const Eigen::Matrix4d& T) {
  const Eigen::Matrix<float, 4, 4, Eigen::RowMajor> m = T.cast<float>();
  return torch::from_blob(const_cast<float*>(m.data()), {4, 4}, torch::kFloat).clone();
}

}  // namespace

std::vector<int> uniform_views(int count, int views) {
  std::vector<int> idx;
  if (count <= views) {
    idx.resize(count);
    std::iota(idx.begin(), idx.end(), 0);
    return idx;
  }
  for (int i = 0; i < views; ++i)
    idx.push_back(views == 1 ? count / 2 : int(std::lround(double(i) * (count - 1) / (views - 1))));
  return idx;
}

FuseSummary fuse_sequences(model::Predictor& predictor, const FuseOptions& o) {
  const auto t_start = Clock::now();
  if (o.views < 0 || o.batch < 1)
    throw std::invalid_argument("fuse_sequences: views must be >= 0 and batch >= 1");
  const auto& info = predictor.info();
  const auto files = data::split_sequence_files(o.sequences, o.split);
  if (files.empty()) throw std::runtime_error("no sequence files found in the given --sequences");
  const data::SequenceDataset d(files, info.width, info.height);
  for (const char* sub : {"single", "fused", "color", "gt"})
    fs::create_directories(fs::path(o.out) / sub);
  if (o.probabilities) fs::create_directories(fs::path(o.out) / "probabilities");

  FuseSummary s;
  int64_t total_views = 0;
  io::Progress progress("fusing", d.size(), "keyframes", o.progress);
  for (int64_t i = 0; i < d.size(); ++i) {
    const auto& seq = d.sequence(i);
    const std::string name = io::sequence_name(d.file(i));
    auto t = Clock::now();
    const data::View key = d.keyframe(i);
    std::vector<int> order(seq.frames.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return seq.frames[a].offset < seq.frames[b].offset; });
    std::vector<int> chosen;
    for (int k : uniform_views(int(order.size()), o.views)) chosen.push_back(order[k]);
    s.load_s += since(t);

    t = Clock::now();
    const torch::Tensor key_scores =
        predictor.scores(key.rgb.unsqueeze(0), key.depth.unsqueeze(0)).cpu();
    s.network_s += since(t);
    torch::Tensor fused = key_scores.clone();
    const torch::Tensor key_depth = key.depth.unsqueeze(0);
    for (size_t b = 0; b < chosen.size(); b += size_t(o.batch)) {
      t = Clock::now();
      std::vector<torch::Tensor> rgb, depth, T;
      for (size_t k = b; k < std::min(chosen.size(), b + size_t(o.batch)); ++k) {
        const data::View v = d.frame(i, chosen[k]);
        rgb.push_back(v.rgb);
        depth.push_back(v.depth);
        T.push_back(pose_tensor(geometry::rigid_inverse(seq.frames[chosen[k]].T_key_frame)));
      }
      const auto frame_depth = torch::stack(depth);
      s.load_s += since(t);
      t = Clock::now();
      const auto scores = predictor.scores(torch::stack(rgb), frame_depth).cpu();
      s.network_s += since(t);
      t = Clock::now();
      fused += warped_score_sum(scores, key_depth, frame_depth, torch::stack(T), key.K,
                                info.occlusion_tol);
      s.fusion_s += since(t);
    }
    t = Clock::now();
    const auto fused_labels = fused[0].argmax(0) + 1;
    s.fusion_s += since(t);

    t = Clock::now();
    const cv::Mat single = data::label_image(key_scores[0].argmax(0) + 1);
    const cv::Mat fused_img = data::label_image(fused_labels);
    const fs::path out(o.out);
    io::write_png((out / "single" / (name + ".png")).string(), single);
    io::write_png((out / "fused" / (name + ".png")).string(), fused_img);
    io::write_png((out / "color" / (name + "_single.png")).string(), io::colorize_labels(single));
    io::write_png((out / "color" / (name + "_fused.png")).string(), io::colorize_labels(fused_img));
    if (key.labels.defined()) {
      const cv::Mat gt = data::label_image(key.labels);
      io::write_png((out / "gt" / (name + ".png")).string(), gt);
      io::write_png((out / "color" / (name + "_gt.png")).string(), io::colorize_labels(gt));
    }
    if (o.probabilities)
      io::write_npy((out / "probabilities" / (name + ".npy")).string(), fused[0].softmax(0));
    s.write_s += since(t);
    total_views += int64_t(chosen.size());
    ++s.keyframes;
    progress.advance();
  }
  progress.finish();
  s.views_per_keyframe = s.keyframes ? double(total_views) / s.keyframes : 0;
  s.seconds = since(t_start);
  io::write_text_atomically((fs::path(o.out) / "summary.json").string(),
                            io::Json::object()
                                    .set("keyframes", s.keyframes)
                                    .set("views_per_keyframe", s.views_per_keyframe)
                                    .set("views_requested", o.views)
                                    .set("model_kind", predictor.kind())
                                    .set("variant", info.variant)
                                    .set("width", info.width)
                                    .set("height", info.height)
                                    .set("seconds", s.seconds)
                                    .set("keyframes_per_s", s.keyframes_per_s())
                                    .set("load_s", s.load_s)
                                    .set("network_s", s.network_s)
                                    .set("fusion_s", s.fusion_s)
                                    .set("write_s", s.write_s)
                                    .set("fusion_share_of_network_plus_fusion", s.fusion_share())
                                    .dump(2) +
                                "\n");
  return s;
}

}  // namespace mvcnet::fusion
