#pragma once

#include <torch/torch.h>

namespace mvcnet::data {

// S sequences, each a labelled keyframe and F tracked frames. Images are RGB in [0, 1]
// and depth in metres (0 = missing); T_frame_key maps keyframe-camera points into the
// frame's camera (the inverse of the sequence file's T_key_frame).
struct MultiViewBatch {
  torch::Tensor key_rgb;       // [S,3,H,W]
  torch::Tensor key_depth;     // [S,1,H,W]
  torch::Tensor key_labels;    // [S,H,W] int64, 0 = void
  torch::Tensor key_K;         // [S,3,3]
  torch::Tensor frame_rgb;     // [S,F,3,H,W]
  torch::Tensor frame_depth;   // [S,F,1,H,W]
  torch::Tensor T_frame_key;   // [S,F,4,4]
  torch::Tensor frame_K;       // [S,F,3,3]
  int64_t first_sequence = 0;  // the global batch's index of sequence 0 (a rank's share)
  int64_t label_seed = -1;     // the batch's label-pooling seed (-1: the model's own rule)

  int64_t sequences() const { return key_rgb.size(0); }
  int64_t frames() const { return frame_rgb.defined() ? frame_rgb.size(1) : 0; }
  // Throws c10::Error naming the field whose shape or dtype is wrong (images, depths,
  // poses and intrinsics all float32, or all float64).
  void validate() const;
};

}  // namespace mvcnet::data
