// What mvcnet-fuse writes for each keyframe, all atomically, under OUT/:
//   single/<name>.png, fused/<name>.png   labels 1..K (argmax + 1)
//   color/<name>_{single,fused,gt}.png    the paper's colours
//   gt/<name>.png                         the keyframe's labels at the model resolution
//   probabilities/<name>.npy              the fused class probabilities (optional)
#pragma once

#include <ATen/ATen.h>

#include <string>

namespace mvcnet::fusion {

void create_output_folders(const std::string& out, bool probabilities);

// single_scores, fused_scores [1,K,H,W]; labels [H,W] (undefined: no ground truth).
void write_keyframe_outputs(const std::string& out, const std::string& name,
                            const at::Tensor& single_scores, const at::Tensor& fused_scores,
                            const at::Tensor& labels, bool probabilities);

}  // namespace mvcnet::fusion
