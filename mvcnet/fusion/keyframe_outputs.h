// What mvcnet-fuse writes for each keyframe, all atomically, under OUT/:
//   single/<name>.png, fused/<name>.png   labels 1..K (argmax + 1)
//   color/<name>_{single,fused,gt}.png    the paper's colours
//   gt/<name>.png                         the keyframe's labels at the model resolution
//   probabilities/<name>.npy              the fused class probabilities [K,H,W] (optional,
//                                         --probabilities; mvcnet-map integrates them)
//   probabilities/single/<name>.npy       the keyframe's own, single-view ones (the same)
//   views/<name>/<frame>.png              each fused view's own labels (<frame>: its index
//                                         in the sequence file), for mvcnet-eval's
//                                         multi-view consistency
#pragma once

#include <ATen/ATen.h>

#include <string>
#include <vector>

namespace mvcnet::fusion {

void create_output_folders(const std::string& out, bool probabilities);

// single_scores, fused_scores [1,K,H,W]; labels [H,W] (undefined: no ground truth).
void write_keyframe_outputs(const std::string& out, const std::string& name,
                            const at::Tensor& single_scores, const at::Tensor& fused_scores,
                            const at::Tensor& labels, bool probabilities);

// scores [N,K,H,W] of the frames `frames` (indices into the sequence's frames) of
// keyframe `name`: views/<name>/<frame>.png, labels 1..K.
void write_view_labels(const std::string& out, const std::string& name, const at::Tensor& scores,
                       const std::vector<int>& frames);

}  // namespace mvcnet::fusion
