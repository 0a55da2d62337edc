#include "mvcnet/fusion/fuse_sequences.h"

#include <spdlog/spdlog.h>

#include <cstdio>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <optional>

#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/data/splits.h"
#include "mvcnet/fusion/keyframe_outputs.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/model/bayesian_fusion.h"
#include "mvcnet/model/device.h"

namespace mvcnet::fusion {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

torch::Tensor pose_tensor(const Eigen::Matrix4d& T) {
  const Eigen::Matrix<float, 4, 4, Eigen::RowMajor> m = T.cast<float>();
  return torch::from_blob(const_cast<float*>(m.data()), {4, 4}, torch::kFloat).clone();
}

// Frames sorted by their offset from the keyframe, `views` of them spread uniformly
// (indices into the sequence's frames).
std::vector<int> choose_views(const io::Sequence& seq, int views) {
  std::vector<int> order(seq.frames.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return seq.frames[a].offset < seq.frames[b].offset; });
  std::vector<int> chosen;
  for (int k : uniform_views(int(order.size()), views)) chosen.push_back(order[k]);
  return chosen;
}

// A chunk of chosen frames, loaded: images stacked, poses T_frame_key.
struct FrameChunk {
  torch::Tensor rgb, depth, T_frame_key;
};

FrameChunk load_frames(const data::SequenceDataset& d, int64_t i, const std::vector<int>& frames) {
  std::vector<torch::Tensor> rgb, depth, T;
  for (int j : frames) {
    const data::View v = d.frame(i, j);
    rgb.push_back(v.rgb);
    depth.push_back(v.depth);
    T.push_back(pose_tensor(geometry::rigid_inverse(d.sequence(i).frames[j].T_key_frame)));
  }
  return {torch::stack(rgb), torch::stack(depth), torch::stack(T)};
}

using model::to_device;

FrameChunk to_device(FrameChunk c, const torch::Device& device) {
  return {to_device(c.rgb, device), to_device(c.depth, device), to_device(c.T_frame_key, device)};
}

void write_summary(const FuseOptions& o, const FuseSummary& s, const model::Predictor& predictor,
                   const data::SequenceDataset& d) {
  const auto& info = predictor.info();
  // Where each keyframe's sequence is, for mvcnet-eval's consistency (absolute: the
  // evaluation may run elsewhere).
  io::Json files = io::Json::object();
  int64_t labelled = 0;  // keyframes with labels: what mvcnet-eval can score
  for (int64_t i = 0; i < d.size(); ++i) labelled += !d.sequence(i).keyframe_labels.empty();
  if (labelled == 0)
    spdlog::info(
        "no keyframe has labels (a recording without them): predictions and "
        "probabilities written, nothing for mvcnet-eval to score");
  for (int64_t i = 0; i < d.size(); ++i)
    files.set(io::keyframe_name(d.file(i), d.sequence(i)),
              std::filesystem::absolute(d.file(i)).string());
  io::write_text_atomically((std::filesystem::path(o.out) / "summary.json").string(),
                            io::Json::object()
                                    .set("provenance", io::provenance_json())
                                    .set("processes", s.processes)
                                    .set("keyframes", s.keyframes)
                                    .set("labelled_keyframes", labelled)
                                    .set("classes", info.class_names)
                                    .set("views_per_keyframe", s.views_per_keyframe)
                                    .set("views_requested", o.views)
                                    .set("model_kind", predictor.kind())
                                    .set("graph", model::to_string(predictor.graph()))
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
                                    .set("sequence_files", files)
                                    .dump(2) +
                                "\n");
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
  const torch::Device device = predictor.device();
  auto files = data::split_sequence_files(o.sequences, o.split);
  if (files.empty()) throw std::runtime_error("no sequence files found in the given --sequences");
  if (!o.scene.empty()) files = data::scene_sequence_files(files, o.scene, "--scene");
  const data::SequenceDataset d(files, info.width, info.height);
  // One keyframe is fused once: two files of one keyframe name (a copied or linked
  // sequence file, or two worlds' scenes of one name) would write one output twice.
  std::map<std::string, std::string> names;
  for (int64_t i = 0; i < d.size(); ++i) {
    const auto [it, fresh] = names.emplace(io::keyframe_name(d.file(i), d.sequence(i)), d.file(i));
    if (!fresh)
      throw std::runtime_error(d.file(i) + " and " + it->second + " both hold keyframe '" +
                               it->first +
                               "' (scene and keyframe timestamp): each keyframe is fused once; "
                               "remove the copy, or fuse different worlds into different --out "
                               "folders");
  }
  const auto world = o.world ? o.world : dist::World::solo();
  const int64_t rank = world->rank(), ranks = world->size();
  // Rank 0 claims the folder (and holds its lock); nobody writes before it has.
  std::optional<io::FolderLock> lock;
  std::string error;
  if (world->leader()) try {
      std::vector<io::InputPath> inputs;
      for (const auto& s : o.sequences) inputs.push_back({s, "--sequences"});
      if (!o.model.empty()) inputs.push_back({o.model, "--model"});
      lock.emplace(io::claim_output_folder(o.out, "--out", "mvcnet-fuse", inputs, {"logs"}));
      create_output_folders(o.out, o.probabilities);
    } catch (const std::exception& e) {
      error = e.what();
      if (ranks == 1) throw;
    }
  world->agree("preparing the output folder", error);

  FuseSummary s;
  int64_t total_views = 0;
  io::Progress progress("fusing", (d.size() - rank + ranks - 1) / ranks, "keyframes",
                        o.progress && world->leader());
  for (int64_t i = rank; i < d.size(); i += ranks) {
    // Stages 1 and 2: load the keyframe (at the model's resolution), choose its views.
    auto t = Clock::now();
    const data::View key = d.keyframe(i, /*need_labels=*/false);
    const std::vector<int> chosen = choose_views(d.sequence(i), o.views);
    s.load_s += since(t);

    // Stage 3, predict (the keyframe here, the frames chunk by chunk below). Network,
    // warping and fusion run on the predictor's device; only the outputs come back.
    t = Clock::now();
    const torch::Tensor key_depth = to_device(key.depth.unsqueeze(0), device);
    const torch::Tensor key_K = to_device(key.K, device);
    const torch::Tensor key_scores =
        predictor.scores(to_device(key.rgb.unsqueeze(0), device), key_depth);
    s.network_s += since(t);
    // Stage 4, fuse: the keyframe's scores plus every chosen frame's, warped, chunk by chunk.
    torch::Tensor fused = key_scores.clone();
    const std::string name = io::keyframe_name(d.file(i), d.sequence(i));
    for (size_t b = 0; b < chosen.size(); b += size_t(o.batch)) {
      t = Clock::now();
      const std::vector<int> frames(chosen.begin() + b,
                                    chosen.begin() + std::min(chosen.size(), b + size_t(o.batch)));
      const auto chunk = to_device(load_frames(d, i, frames), device);
      s.load_s += since(t);
      t = Clock::now();
      const auto scores = predictor.scores(chunk.rgb, chunk.depth);
      s.network_s += since(t);
      t = Clock::now();
      write_view_labels(o.out, name, scores.cpu(), frames);
      s.write_s += since(t);
      t = Clock::now();
      fused += model::warped_score_sum(scores, key_depth, chunk.depth, chunk.T_frame_key, key_K,
                                       info.occlusion_tol);
      s.fusion_s += since(t);
    }

    // Stage 5, write.
    t = Clock::now();
    write_keyframe_outputs(o.out, name, key_scores.cpu(), fused.cpu(), key.labels, o.probabilities);
    s.write_s += since(t);
    total_views += int64_t(chosen.size());
    ++s.keyframes;
    progress.advance();
  }
  progress.finish();
  if (ranks > 1) {
    char mine[256];
    std::snprintf(mine, sizeof mine, "%d %lld %.17g %.17g %.17g %.17g", s.keyframes,
                  static_cast<long long>(total_views), s.load_s, s.network_s, s.fusion_s,
                  s.write_s);
    FuseSummary all;
    total_views = 0;
    for (const auto& r : world->all_gather(mine)) {
      FuseSummary p;
      long long views = 0;
      std::sscanf(r.c_str(), "%d %lld %lg %lg %lg %lg", &p.keyframes, &views, &p.load_s,
                  &p.network_s, &p.fusion_s, &p.write_s);
      all.keyframes += p.keyframes;
      total_views += views;
      all.load_s += p.load_s;
      all.network_s += p.network_s;
      all.fusion_s += p.fusion_s;
      all.write_s += p.write_s;
    }
    s = all;
    s.processes = int(ranks);
  }
  s.views_per_keyframe = s.keyframes ? double(total_views) / s.keyframes : 0;
  s.seconds = since(t_start);
  if (world->leader()) write_summary(o, s, predictor, d);
  world->finish();
  return s;
}

}  // namespace mvcnet::fusion
