#include "mvcnet/model/mvcnet.h"

#include <stdexcept>

#include "mvcnet_ops/ops.h"

namespace mvcnet::model {

std::string to_string(Variant v) {
  switch (v) {
    case Variant::kMono:
      return "mono";
    case Variant::kAugment:
      return "augment";
    case Variant::kBayesian:
      return "bayesian";
    case Variant::kMaxPool:
      return "maxpool";
  }
  return "?";
}

Variant variant_from_string(const std::string& s) {
  for (auto v : {Variant::kMono, Variant::kAugment, Variant::kBayesian, Variant::kMaxPool})
    if (to_string(v) == s) return v;
  throw std::invalid_argument("variant must be one of mono, augment, bayesian, maxpool; got '" + s +
                              "'");
}

// pool_grid averages the fine normalised coordinates, i.e. it gives the fine-resolution
// position of each block's centre. With align_corners=True normalisation that is not
// the same number as the coarse map's position of that point (coarse pixel i is centred
// on fine pixel f*i + (f-1)/2): re-express it in the coarse map's coordinates, so that
// the identity pose warps every scale onto itself. Exact where H and W are multiples
// of f (all scales at 240x320); the last, partial block of other sizes is approximate.
torch::Tensor coarse_grid_coordinates(const torch::Tensor& pooled, const torch::Tensor& valid,
                                      int64_t f, int64_t H, int64_t W) {
  auto axis = [&](const torch::Tensor& g, int64_t fine) {
    const int64_t coarse = (fine + f - 1) / f;
    if (coarse < 2) return torch::zeros_like(g);
    auto u = (g + 1) * (0.5 * double(fine - 1));      // fine pixels
    auto uc = (u - 0.5 * double(f - 1)) / double(f);  // coarse pixels
    return uc * (2.0 / double(coarse - 1)) - 1;
  };
  auto g = torch::stack({axis(pooled.select(3, 0), W), axis(pooled.select(3, 1), H)}, 3);
  return torch::where(valid.unsqueeze(3), g, torch::full({}, -2.0, g.options()));
}

ScaleGrids keyframe_grids(const data::MultiViewBatch& b, double occlusion_tol) {
  const int64_t S = b.sequences(), F = b.frames(), H = b.key_rgb.size(2), W = b.key_rgb.size(3);
  auto depth_key = b.key_depth.repeat_interleave(F, 0);
  auto K_key = b.key_K.repeat_interleave(F, 0);
  auto [grid, valid] = ops::depth_warp_grid(depth_key, b.T_frame_key.reshape({S * F, 4, 4}), K_key,
                                            b.frame_K.reshape({S * F, 3, 3}), H, W,
                                            b.frame_depth.reshape({S * F, 1, H, W}), occlusion_tol);
  ScaleGrids out;
  for (int64_t s = 0; s < kNumScales; ++s) {
    const int64_t f = scale_factor(s);
    if (f == 1) {
      out.grid.push_back(grid);
      out.valid.push_back(valid);
    } else {
      auto [g, v] = ops::pool_grid(grid, valid, f);
      out.grid.push_back(coarse_grid_coordinates(g, v, f, H, W));
      out.valid.push_back(v);
    }
  }
  return out;
}

MVCNetImpl::MVCNetImpl(FuseNet net, Variant variant, LossOptions loss, double occlusion_tol)
    : net_(register_module("net", std::move(net))),
      variant_(variant),
      loss_(std::move(loss)),
      occlusion_tol_(occlusion_tol) {}

VariantOutput MVCNetImpl::forward(const data::MultiViewBatch& batch) {
  batch.validate();
  const int64_t S = batch.sequences(), F = batch.frames();
  TORCH_CHECK(variant_ == Variant::kMono || F > 0, "MVCNet ", to_string(variant_),
              ": the batch has no tracked frames");
  VariantOutput out;
  out.labels = labels_per_scale(batch.key_labels, loss_.label_seed);

  if (variant_ == Variant::kMono) {
    auto net_out = net_->forward(batch.key_rgb, batch.key_depth);
    auto losses = deep_supervision_loss(net_out.scores, out.labels, loss_);
    out.loss = losses.total;
    out.scale_losses = losses.scales;
    out.predictions = net_out.scores;
    return out;
  }

  // All views through the shared network in one batch: keyframes first, then frames.
  const int64_t H = batch.key_rgb.size(2), W = batch.key_rgb.size(3);
  auto rgb = torch::cat({batch.key_rgb, batch.frame_rgb.reshape({S * F, 3, H, W})});
  auto depth = torch::cat({batch.key_depth, batch.frame_depth.reshape({S * F, 1, H, W})});
  auto net_out = net_->forward(rgb, depth);
  const auto grids = keyframe_grids(batch, occlusion_tol_);

  std::vector<torch::Tensor> supervised_scores, supervised_labels;
  for (int64_t s = 0; s < kNumScales; ++s) {
    const auto& grid = grids.grid[s];
    const auto& valid = grids.valid[s];
    const int64_t h = valid.size(1), w = valid.size(2);
    auto key_scores = net_out.scores[s].slice(0, 0, S);
    switch (variant_) {
      case Variant::kAugment: {
        auto warped = ops::warp_bilinear(net_out.scores[s].slice(0, S), grid, valid);
        // Keyframe labels where the warp is valid, void elsewhere.
        auto frame_labels = out.labels[s].repeat_interleave(F, 0).masked_fill(~valid, 0);
        supervised_scores.push_back(torch::cat({key_scores, warped}));
        supervised_labels.push_back(torch::cat({out.labels[s], frame_labels}));
        out.predictions.push_back(key_scores);
        break;
      }
      case Variant::kBayesian: {
        auto warped = ops::warp_bilinear(net_out.scores[s].slice(0, S), grid, valid);
        // Sum of log-likelihoods; warped scores are 0 where a frame does not see the pixel.
        auto fused = key_scores + warped.view({S, F, -1, h, w}).sum(1);
        supervised_scores.push_back(fused);
        supervised_labels.push_back(out.labels[s]);
        out.predictions.push_back(fused);
        break;
      }
      case Variant::kMaxPool: {
        const auto& feats = net_out.features[s];
        const int64_t C = feats.size(1);
        auto warped = ops::warp_bilinear(feats.slice(0, S), grid, valid);
        auto views = torch::cat(
            {feats.slice(0, 0, S).unsqueeze(0), warped.view({S, F, C, h, w}).transpose(0, 1)});
        auto masks = torch::cat(
            {torch::ones({1, S, h, w}, valid.options()), valid.view({S, F, h, w}).transpose(0, 1)});
        auto pooled = std::get<0>(ops::view_max_pool(views, masks));
        auto scores = net_->classify(s, pooled);
        supervised_scores.push_back(scores);
        supervised_labels.push_back(out.labels[s]);
        out.predictions.push_back(scores);
        break;
      }
      case Variant::kMono:
        break;
    }
  }
  auto losses = deep_supervision_loss(supervised_scores, supervised_labels, loss_);
  out.loss = losses.total;
  out.scale_losses = losses.scales;
  return out;
}

}  // namespace mvcnet::model
