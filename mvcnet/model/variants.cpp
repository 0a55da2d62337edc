#include "mvcnet/model/variants.h"

#include <stdexcept>

#include "mvcnet/model/bayesian_fusion.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::model {
namespace {

// A fused prediction's supervision, with the keyframe's own scores beside it when the
// keyframe loss is on (one cross entropy over both, each labelled pixel counted twice).
ScaleSupervision fused_supervision(const ScaleViews& v, const torch::Tensor& fused) {
  if (!v.keyframe_loss) return {fused, v.key_labels, fused};
  return {torch::cat({fused, v.key_scores}), torch::cat({v.key_labels, v.key_labels}), fused};
}

ScaleSupervision mono(const ScaleViews& v) { return {v.key_scores, v.key_labels, v.key_scores}; }

// The keyframe loss plus each frame's scores warped into the keyframe against the
// keyframe labels, void where the warp is invalid.
ScaleSupervision augment(const ScaleViews& v) {
  auto warped = ops::warp_bilinear(v.frame_scores, v.grid, v.valid);
  auto frame_labels = v.key_labels.repeat_interleave(v.F, 0).masked_fill(~v.valid, 0);
  return {torch::cat({v.key_scores, warped}), torch::cat({v.key_labels, frame_labels}),
          v.key_scores};
}

// Paper eq. 8: keyframe scores plus the warped frame scores, then supervised.
ScaleSupervision bayesian(const ScaleViews& v) {
  auto fused = v.key_scores + warped_score_sum(v.frame_scores, v.grid, v.valid, v.F);
  return fused_supervision(v, fused);
}

// view_max_pool over the keyframe's and the warped frames' features (invalid warps
// excluded), then the shared classifier of the scale.
ScaleSupervision maxpool(const ScaleViews& v) {
  const int64_t S = v.S, F = v.F, C = v.key_features.size(1);
  const int64_t h = v.valid.size(1), w = v.valid.size(2);
  auto warped = ops::warp_bilinear(v.frame_features, v.grid, v.valid).view({S, F, C, h, w});
  // [1 + F, S, C, h, w]; channels-last features stay so per view (torch::cat would make
  // the 5-D result NCHW, and view_max_pool runs on either without a copy).
  torch::Tensor views;
  if (v.key_features.suggest_memory_format() == torch::MemoryFormat::ChannelsLast) {
    views = torch::empty({1 + F, S, h, w, C}, v.key_features.options()).permute({0, 1, 4, 2, 3});
    views[0].copy_(v.key_features);
    views.slice(0, 1).copy_(warped.transpose(0, 1));
  } else {
    views = torch::cat({v.key_features.unsqueeze(0), warped.transpose(0, 1)});
  }
  auto masks = torch::cat(
      {torch::ones({1, S, h, w}, v.valid.options()), v.valid.view({S, F, h, w}).transpose(0, 1)});
  auto pooled = std::get<0>(ops::view_max_pool(views, masks));
  auto scores = v.net->classify(v.scale, pooled);
  return fused_supervision(v, scores);
}

}  // namespace

const std::vector<VariantSpec>& variants() {
  static const std::vector<VariantSpec> table{
      {"mono", false, "deep supervision on the keyframes only (the single-view baseline)", mono},
      {"augment", true, "+ each frame's warped scores supervised by the keyframe labels", augment},
      {"bayesian", true, "keyframe + warped frame scores summed, then supervised (eq. 8)",
       bayesian},
      {"maxpool", true, "keyframe + warped frame features max-pooled, classified, supervised",
       maxpool},
  };
  return table;
}

std::vector<std::string> variant_names() {
  std::vector<std::string> names;
  for (const auto& v : variants()) names.push_back(v.name);
  return names;
}

const VariantSpec& variant(const std::string& name) {
  std::string list;
  for (const auto& v : variants()) {
    if (name == v.name) return v;
    list += (list.empty() ? "" : ", ") + std::string(v.name);
  }
  throw std::invalid_argument("variant must be one of " + list + "; got '" + name + "'");
}

}  // namespace mvcnet::model
