// Small models and multi-view batches for the model tests.
#pragma once

#include <torch/torch.h>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/data/multiview_batch.h"

namespace mvcnet::test {

inline model::FuseNetOptions tiny_options(int64_t classes = 5, double dropout = 0.0) {
  model::FuseNetOptions o;
  o.num_classes = classes;
  o.width = 0.0625;  // 4..32 channels
  o.dropout = dropout;
  return o;
}

inline torch::Tensor pinhole(int64_t H, int64_t W) {
  const double f = 0.9 * W;
  return torch::tensor({f, 0.0, (W - 1) / 2.0, 0.0, f, (H - 1) / 2.0, 0.0, 0.0, 1.0}, torch::kFloat)
      .view({3, 3});
}

// Smooth depth in metres, no holes.
inline torch::Tensor smooth_depth(int64_t N, int64_t H, int64_t W) {
  auto u = torch::arange(W, torch::kFloat).view({1, 1, 1, W});
  auto v = torch::arange(H, torch::kFloat).view({1, 1, H, 1});
  return (2.0 + 0.5 * v / H + 0.2 * torch::sin(u / 5.0)).expand({N, 1, H, W}).contiguous();
}

// S sequences of F frames. identical = true: every frame is its keyframe with the
// identity pose; otherwise frames are the keyframe's images under a small motion
// (the images are not re-rendered: geometry is only approximately consistent).
inline data::MultiViewBatch make_batch(int64_t S, int64_t F, int64_t H, int64_t W, int64_t classes,
                                        bool identical, uint64_t seed = 1) {
  auto gen = at::detail::createCPUGenerator(seed);
  data::MultiViewBatch b;
  b.key_rgb = torch::rand({S, 3, H, W}, gen);
  b.key_depth = smooth_depth(S, H, W);
  b.key_labels = torch::randint(0, classes + 1, {S, H, W}, gen, torch::kLong);
  b.key_K = pinhole(H, W).expand({S, 3, 3}).contiguous();
  b.frame_rgb = identical ? b.key_rgb.unsqueeze(1).repeat({1, F, 1, 1, 1})
                          : torch::rand({S, F, 3, H, W}, gen);
  b.frame_depth = b.key_depth.unsqueeze(1).repeat({1, F, 1, 1, 1});
  auto T = torch::eye(4).repeat({S, F, 1, 1});
  if (!identical) T.select(3, 3).slice(2, 0, 1).fill_(0.02);  // 2 cm along x
  b.T_frame_key = T;
  b.frame_K = b.key_K.unsqueeze(1).repeat({1, F, 1, 1});
  return b;
}

}  // namespace mvcnet::test
