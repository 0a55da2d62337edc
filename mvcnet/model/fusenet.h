// FuseNet (Hazirbas et al., ACCV 2016) with multi-scale heads, as MVCNet uses it:
// two VGG16-BN encoders (RGB blocks 1-5, depth blocks 1..F) whose depth features are
// added into the RGB branch after each fused block, a decoder of memorised unpooling
// and conv-BN-ReLU layers, and a classifier after every decoder block.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "mvcnet/model/fusenet_options.h"
#include "mvcnet/model/replica_group.h"

namespace mvcnet::model {

// Per decoder scale, coarse (H/16) to fine (H): class scores [N,K,h,w] and the decoder
// features [N,C_s,h,w] that the scale's classifier reads.
struct FuseNetOutput {
  std::vector<torch::Tensor> scores;
  std::vector<torch::Tensor> features;
};

// A stack of 3x3 conv + BatchNorm + ReLU layers, with optional dropout after the first.
class ConvStackImpl : public torch::nn::Module {
 public:
  ConvStackImpl(int64_t in_channels, const std::vector<int64_t>& out_channels,
                double dropout_after_first);
  torch::Tensor forward(torch::Tensor x);
  std::vector<torch::nn::Conv2d>& convs() { return convs_; }
  std::vector<torch::nn::BatchNorm2d>& norms() { return norms_; }
  // In training, normalise with the statistics of all replicas' batches (null: this
  // batch's, as BatchNorm2d does).
  void synchronise_batch_norm(std::shared_ptr<ReplicaGroup> replicas) { replicas_ = replicas; }
  // In training too, normalise with the running statistics and leave them as they are
  // (the affine parameters still learn): fine-tuning with batches of few scenes.
  void freeze_batch_norm(bool frozen) { frozen_ = frozen; }

 private:
  std::vector<torch::nn::Conv2d> convs_;
  std::vector<torch::nn::BatchNorm2d> norms_;
  std::shared_ptr<ReplicaGroup> replicas_;
  bool frozen_ = false;
  torch::nn::Dropout dropout_{nullptr};
};
TORCH_MODULE(ConvStack);

class FuseNetImpl : public torch::nn::Module {
 public:
  explicit FuseNetImpl(const FuseNetOptions& options);

  // rgb [N,3,H,W] in [0, 1], depth [N,1,H,W] in metres (0 or NaN = missing). Any size.
  FuseNetOutput forward(const torch::Tensor& rgb, const torch::Tensor& depth);
  // The classifier of scale s applied to decoder-like features (MaxPool variant).
  torch::Tensor classify(int64_t scale, const torch::Tensor& features);

  torch::Tensor normalize_rgb(const torch::Tensor& rgb) const;
  torch::Tensor normalize_depth(const torch::Tensor& depth) const;

  const FuseNetOptions& options() const { return options_; }
  // Synchronised batch norm in every conv stack (model/sync_batch_norm.h); null: off.
  void synchronise_batch_norm(std::shared_ptr<ReplicaGroup> replicas);
  // Frozen batch norm in every conv stack (ConvStackImpl::freeze_batch_norm).
  void freeze_batch_norm(bool frozen);
  std::vector<ConvStack>& rgb_encoder() { return rgb_blocks_; }
  std::vector<ConvStack>& depth_encoder() { return depth_blocks_; }
  std::vector<ConvStack>& decoder() { return decoder_blocks_; }
  std::vector<torch::nn::Conv2d>& heads() { return heads_; }

 private:
  FuseNetOptions options_;
  std::vector<ConvStack> rgb_blocks_, depth_blocks_, decoder_blocks_;
  std::vector<torch::nn::Conv2d> heads_;
  torch::nn::Dropout encoder_dropout_{nullptr};
  torch::Tensor rgb_mean_, rgb_std_;  // buffers [1,3,1,1]
};
TORCH_MODULE(FuseNet);

}  // namespace mvcnet::model
