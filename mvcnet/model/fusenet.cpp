#include "mvcnet/model/fusenet.h"

#include <string>

#include "mvcnet/model/sync_batch_norm.h"

namespace mvcnet::model {

namespace F = torch::nn::functional;

ConvStackImpl::ConvStackImpl(int64_t in_channels, const std::vector<int64_t>& out_channels,
                             double dropout_after_first) {
  int64_t in = in_channels;
  for (size_t i = 0; i < out_channels.size(); ++i) {
    auto conv = register_module(
        "conv" + std::to_string(i),
        torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out_channels[i], 3).padding(1)));
    auto bn = register_module("bn" + std::to_string(i), torch::nn::BatchNorm2d(out_channels[i]));
    // He initialisation for ReLU layers (VGG16 import overwrites the encoder).
    torch::nn::init::kaiming_normal_(conv->weight, 0.0, torch::kFanOut, torch::kReLU);
    torch::nn::init::zeros_(conv->bias);
    convs_.push_back(conv);
    norms_.push_back(bn);
    in = out_channels[i];
  }
  if (dropout_after_first > 0)
    dropout_ = register_module("dropout", torch::nn::Dropout(dropout_after_first));
}

torch::Tensor ConvStackImpl::forward(torch::Tensor x) {
  for (size_t i = 0; i < convs_.size(); ++i) {
    // In-place ReLU: BatchNorm's backward needs its input, not its output.
    x = convs_[i]->forward(x);
    auto& bn = *norms_[i];
    if (frozen_ && is_training())
      x = F::batch_norm(
          x, bn.running_mean, bn.running_var,
          F::BatchNormFuncOptions().weight(bn.weight).bias(bn.bias).training(false).eps(
              bn.options.eps()));
    else
      x = replicas_ && is_training() ? sync_batch_norm(x, bn, *replicas_) : bn.forward(x);
    x.relu_();
    if (i == 0 && dropout_) x = dropout_->forward(x);
  }
  return x;
}

FuseNetImpl::FuseNetImpl(const FuseNetOptions& options) : options_(options) {
  options_.validate();
  const auto& o = options_;
  int64_t rgb_in = 3, depth_in = 1;
  for (int64_t b = 0; b < 5; ++b) {
    std::vector<int64_t> ch(kEncoderConvs[b], o.channels(kEncoderChannels[b]));
    rgb_blocks_.push_back(register_module("rgb" + std::to_string(b + 1), ConvStack(rgb_in, ch, 0)));
    rgb_in = ch.back();
    if (b < o.fused_blocks) {
      depth_blocks_.push_back(
          register_module("depth" + std::to_string(b + 1), ConvStack(depth_in, ch, 0)));
      depth_in = ch.back();
    }
  }
  int64_t in = rgb_in;
  for (int64_t b = 0; b < 5; ++b) {
    std::vector<int64_t> ch;
    for (int64_t c : kDecoderChannels[b]) ch.push_back(o.channels(c));
    const double drop = b < 3 ? o.dropout : 0.0;  // decoder blocks 5, 4, 3
    decoder_blocks_.push_back(
        register_module("decoder" + std::to_string(5 - b), ConvStack(in, ch, drop)));
    in = ch.back();
    auto head = register_module("head" + std::to_string(b),
                                torch::nn::Conv2d(torch::nn::Conv2dOptions(in, o.num_classes, 1)));
    torch::nn::init::kaiming_normal_(head->weight, 0.0, torch::kFanIn, torch::kLinear);
    torch::nn::init::zeros_(head->bias);
    heads_.push_back(head);
  }
  if (o.dropout > 0)
    encoder_dropout_ = register_module("encoder_dropout", torch::nn::Dropout(o.dropout));
  rgb_mean_ = register_buffer(
      "rgb_mean", torch::tensor({o.rgb_mean[0], o.rgb_mean[1], o.rgb_mean[2]}, torch::kFloat)
                      .view({1, 3, 1, 1}));
  rgb_std_ = register_buffer(
      "rgb_std",
      torch::tensor({o.rgb_std[0], o.rgb_std[1], o.rgb_std[2]}, torch::kFloat).view({1, 3, 1, 1}));
}

torch::Tensor FuseNetImpl::normalize_rgb(const torch::Tensor& rgb) const {
  return (rgb - rgb_mean_) / rgb_std_;
}

torch::Tensor FuseNetImpl::normalize_depth(const torch::Tensor& depth) const {
  auto valid = depth > 0;  // false for NaN as well
  auto d = torch::where(valid, depth, torch::zeros_like(depth));
  if (options_.depth_normalization == DepthNormalization::kScale)
    return (d / options_.max_depth).clamp(0.0, 1.0);
  // Per image: (d - min) / (max - min) over valid pixels; 0 where missing.
  auto big = torch::full_like(d, 1e30);
  auto dmin = torch::where(valid, d, big).amin({1, 2, 3}, true);
  auto dmax = d.amax({1, 2, 3}, true);
  auto range = (dmax - dmin).clamp_min(1e-6);
  return torch::where(valid, (d - dmin) / range, torch::zeros_like(d));
}

FuseNetOutput FuseNetImpl::forward(const torch::Tensor& rgb, const torch::Tensor& depth) {
  TORCH_CHECK(rgb.dim() == 4 && rgb.size(1) == 3, "FuseNet: rgb must be [N,3,H,W], got ",
              rgb.sizes());
  TORCH_CHECK(depth.dim() == 4 && depth.size(1) == 1 && depth.size(0) == rgb.size(0) &&
                  depth.size(2) == rgb.size(2) && depth.size(3) == rgb.size(3),
              "FuseNet: depth must be [N,1,H,W] matching rgb ", rgb.sizes(), ", got ",
              depth.sizes());
  auto x = normalize_rgb(rgb);
  auto d = normalize_depth(depth);
  std::vector<torch::Tensor> indices;
  std::vector<std::vector<int64_t>> sizes;
  const int64_t fused = options_.fused_blocks;
  for (int64_t b = 0; b < 5; ++b) {
    x = rgb_blocks_[b]->forward(x);
    if (b < fused) {
      d = depth_blocks_[b]->forward(d);
      x = x + d;  // out of place: the ReLU before it ran in place
    }
    sizes.push_back({x.size(2), x.size(3)});
    // ceil_mode: scale k has exactly ceil(H / 2^k) rows, like the label and grid pooling.
    auto [pooled, idx] = torch::max_pool2d_with_indices(x, 2, 2, 0, 1, /*ceil_mode=*/true);
    x = pooled;
    indices.push_back(idx);
    if (b + 1 < fused) d = torch::max_pool2d(d, 2, 2, 0, 1, /*ceil_mode=*/true);
    if (b >= 2 && encoder_dropout_) x = encoder_dropout_->forward(x);
  }
  FuseNetOutput out;
  for (int64_t s = 0; s < 5; ++s) {
    const int64_t b = 4 - s;  // the encoder block whose pooling this unpooling undoes
    x = torch::max_unpool2d(x, indices[b], sizes[b]);
    x = decoder_blocks_[s]->forward(x);
    out.features.push_back(x);
    out.scores.push_back(heads_[s]->forward(x));
  }
  return out;
}

torch::Tensor FuseNetImpl::classify(int64_t scale, const torch::Tensor& features) {
  TORCH_CHECK(scale >= 0 && scale < kNumScales, "FuseNet::classify: scale must be in [0, 5), got ",
              scale);
  return heads_[scale]->forward(features);
}

void FuseNetImpl::synchronise_batch_norm(std::shared_ptr<ReplicaGroup> replicas) {
  for (auto* blocks : {&rgb_blocks_, &depth_blocks_, &decoder_blocks_})
    for (auto& b : *blocks) b->synchronise_batch_norm(replicas);
}

void FuseNetImpl::freeze_batch_norm(bool frozen) {
  for (auto* blocks : {&rgb_blocks_, &depth_blocks_, &decoder_blocks_})
    for (auto& b : *blocks) b->freeze_batch_norm(frozen);
}

}  // namespace mvcnet::model
