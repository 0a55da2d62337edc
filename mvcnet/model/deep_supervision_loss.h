// Deep supervision (paper Sec. III-B): cross entropy at every decoder scale against the
// full-resolution labels pooled with stochastic_label_pool, void ignored.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "mvcnet/model/replica_group.h"

namespace mvcnet::model {

struct LossOptions {
  std::vector<double> scale_weights{1, 1, 1, 1,
                                    1};  // coarse to fine; the loss is their weighted sum
  torch::Tensor class_weights;           // optional [K] (e.g. median frequency balancing)
  int64_t label_seed = -1;               // -1: draw from the global generator (torch::manual_seed)
  // Data-parallel replicas (null: one process). Each scale's loss is then normalised by
  // the labelled-pixel weight of all replicas' batches, times their number, so that the
  // mean over the replicas is the loss of the whole batch in one process.
  std::shared_ptr<ReplicaGroup> replicas;
  // Variants that supervise a fused keyframe prediction (Bayesian, MaxPool): the
  // keyframe's own scores join that cross entropy, as Augment's do (ScaleViews).
  bool keyframe_loss = false;
};

// Labels [N,H,W] (0 = void, 1..K) pooled to every scale's size (factors 16, 8, 4, 2, 1).
// Image n's draw depends only on the seed (one drawn from the global generator when
// -1), first_image + n and the scale: a batch split across replicas, each passing the
// global index of its first image, pools exactly the labels of the whole batch.
std::vector<torch::Tensor> labels_per_scale(const torch::Tensor& labels, int64_t seed = -1,
                                            int64_t first_image = 0);

// Mean cross entropy of scores [N,K,h,w] against labels [N,h,w] over non-void pixels
// (weighted mean when class weights are given). A map without any labelled pixel
// contributes 0, still connected to the graph.
torch::Tensor masked_cross_entropy(const torch::Tensor& scores, const torch::Tensor& labels,
                                   const torch::Tensor& class_weights = {});

// Its two parts: the (weighted) sum of the pixels' cross entropies, and the sum of their
// weights (the number of labelled pixels without class weights; double, on scores' device).
struct CrossEntropyTerms {
  torch::Tensor sum, weight;
};
CrossEntropyTerms masked_cross_entropy_terms(const torch::Tensor& scores,
                                             const torch::Tensor& labels,
                                             const torch::Tensor& class_weights = {});

struct ScaleLosses {
  torch::Tensor total;                // weighted sum over scales
  std::vector<torch::Tensor> scales;  // per scale, unweighted
};

// Weighted sum over scales of masked_cross_entropy(scores[s], labels[s]).
ScaleLosses deep_supervision_loss(const std::vector<torch::Tensor>& scores,
                                  const std::vector<torch::Tensor>& labels,
                                  const LossOptions& options);

// Median frequency balancing (Eigen & Fergus): freq_c = pixels of class c / pixels of
// the images that contain c; weight_c = median(freq) / freq_c, 0 for absent classes.
// pixel_counts[c] and image_pixels[c] for classes 1..K at index c - 1.
torch::Tensor median_frequency_weights(const std::vector<double>& pixel_counts,
                                       const std::vector<double>& image_pixels);

}  // namespace mvcnet::model
