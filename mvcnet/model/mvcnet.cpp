#include "mvcnet/model/mvcnet.h"

#include <stdexcept>

#include "mvcnet_ops/ops.h"

namespace mvcnet::model {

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

MVCNetImpl::MVCNetImpl(FuseNet net, const VariantSpec& variant, LossOptions loss,
                       double occlusion_tol)
    : net_(register_module("net", std::move(net))),
      variant_(variant),
      loss_(std::move(loss)),
      occlusion_tol_(occlusion_tol) {}

VariantOutput MVCNetImpl::forward(const data::MultiViewBatch& batch) {
  batch.validate();
  const int64_t S = batch.sequences(), F = variant_.needs_frames ? batch.frames() : 0;
  TORCH_CHECK(!variant_.needs_frames || F > 0, "MVCNet ", variant_.name,
              ": the batch has no tracked frames");
  VariantOutput out;
  const int64_t seed = batch.label_seed >= 0 ? batch.label_seed : loss_.label_seed;
  out.labels = labels_per_scale(batch.key_labels, seed, batch.first_sequence);

  // All views through the shared network in one batch: keyframes first, then frames.
  FuseNetOutput net_out;
  ScaleGrids grids;
  if (F == 0) {
    net_out = net_->forward(batch.key_rgb, batch.key_depth);
  } else {
    const int64_t H = batch.key_rgb.size(2), W = batch.key_rgb.size(3);
    net_out =
        net_->forward(torch::cat({batch.key_rgb, batch.frame_rgb.reshape({S * F, 3, H, W})}),
                      torch::cat({batch.key_depth, batch.frame_depth.reshape({S * F, 1, H, W})}));
    grids = keyframe_grids(batch, occlusion_tol_);
  }

  std::vector<torch::Tensor> supervised_scores, supervised_labels;
  for (int64_t s = 0; s < kNumScales; ++s) {
    ScaleViews views;
    views.scale = s;
    views.S = S;
    views.F = F;
    views.key_scores = net_out.scores[s].slice(0, 0, S);
    views.key_features = net_out.features[s].slice(0, 0, S);
    views.key_labels = out.labels[s];
    views.keyframe_loss = loss_.keyframe_loss;
    views.net = net_.ptr();
    if (F > 0) {
      views.frame_scores = net_out.scores[s].slice(0, S);
      views.frame_features = net_out.features[s].slice(0, S);
      views.grid = grids.grid[s];
      views.valid = grids.valid[s];
    }
    auto supervision = variant_.supervise(views);
    supervised_scores.push_back(std::move(supervision.scores));
    supervised_labels.push_back(std::move(supervision.labels));
    out.predictions.push_back(std::move(supervision.prediction));
  }
  auto losses = deep_supervision_loss(supervised_scores, supervised_labels, loss_);
  out.loss = losses.total;
  out.scale_losses = losses.scales;
  return out;
}

}  // namespace mvcnet::model
