// MVCNet (paper Sec. IV): one FuseNet shared by all views of a multi-view batch, the
// frames' outputs warped into the keyframe at every decoder scale and supervised by the
// variant's rule (mvcnet/model/variants.h).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>

#include <string>
#include <vector>

#include "mvcnet/data/multiview_batch.h"
#include "mvcnet/model/deep_supervision_loss.h"
#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/variants.h"

namespace mvcnet::model {

struct VariantOutput {
  torch::Tensor loss;
  std::vector<torch::Tensor> scale_losses;  // per scale, coarse to fine
  // Per scale, the keyframe scores the loss supervised ([S,K,h,w]): the keyframe's own
  // (Mono, Augment), the fused sum (Bayesian) or the pooled features' (MaxPool).
  std::vector<torch::Tensor> predictions;
  std::vector<torch::Tensor> labels;  // per scale, the keyframe labels used
};

// Warping grids of every frame into its keyframe, computed once at input resolution
// and average-pooled to each decoder scale.
struct ScaleGrids {
  std::vector<torch::Tensor> grid, valid;  // per scale: [S*F,h,w,2], [S*F,h,w]
};
ScaleGrids keyframe_grids(const data::MultiViewBatch& batch, double occlusion_tol);

// A pool_grid result (block means of a grid normalised for an H x W source) expressed
// in the normalised coordinates of the source's ceil(H/f) x ceil(W/f) scale.
torch::Tensor coarse_grid_coordinates(const torch::Tensor& pooled, const torch::Tensor& valid,
                                      int64_t f, int64_t H, int64_t W);

class MVCNetImpl : public torch::nn::Module {
 public:
  MVCNetImpl(FuseNet net, const VariantSpec& variant, LossOptions loss = {},
             double occlusion_tol = 0.05);
  VariantOutput forward(const data::MultiViewBatch& batch);

  FuseNet& net() { return net_; }
  const VariantSpec& variant() const { return variant_; }

 private:
  FuseNet net_;
  const VariantSpec& variant_;
  LossOptions loss_;
  double occlusion_tol_;
};
TORCH_MODULE(MVCNet);

}  // namespace mvcnet::model
