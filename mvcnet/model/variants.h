// The MVCNet training variants (paper Sec. IV) in one table: a variant is its name (the
// spelling of configs, checkpoints and exports), whether its batches need tracked
// frames, and its rule: what it supervises at each decoder scale. Adding a variant is a
// row here, its rule in variants.cpp and its test.
#pragma once

#include <torch/nn/module.h>

#include <string>
#include <vector>

#include "mvcnet/model/fusenet.h"

namespace mvcnet::model {

// One decoder scale of a multi-view batch of S keyframes and F frames per keyframe,
// all views through the shared network (keyframes first, then the frames of keyframe
// 0, 1, ...). Without frames (F = 0) only the keyframe parts are defined.
struct ScaleViews {
  int64_t scale = 0, S = 0, F = 0;
  torch::Tensor key_scores, frame_scores;      // [S,K,h,w], [S*F,K,h,w]
  torch::Tensor key_features, frame_features;  // [S,C,h,w], [S*F,C,h,w] (what the classifier reads)
  torch::Tensor grid, valid;                   // frames -> keyframe warp at this scale
  torch::Tensor key_labels;                    // [S,h,w] stochastic_label_pool'ed, 0 = void
  bool keyframe_loss = false;        // Bayesian, MaxPool: the keyframe's own scores supervised too
  std::shared_ptr<FuseNetImpl> net;  // for its classifier of this scale
};

// What a variant's loss sees at one scale: scores against labels (one cross entropy
// over all their labelled pixels), and the keyframe prediction it supervised.
struct ScaleSupervision {
  torch::Tensor scores, labels, prediction;
};

struct VariantSpec {
  const char* name;
  bool needs_frames;    // batches need tracked frames (data.frames_per_sequence >= 1)
  const char* summary;  // one line, for docs and help texts
  ScaleSupervision (*supervise)(const ScaleViews& views);
};

// mono, augment, bayesian, maxpool.
const std::vector<VariantSpec>& variants();
std::vector<std::string> variant_names();
// Throws std::invalid_argument listing the names.
const VariantSpec& variant(const std::string& name);

}  // namespace mvcnet::model
