// Single-view segmentation of a dataset's keyframes, as training validates and as
// mvcnet-eval would score it.
#pragma once

#include <torch/torch.h>

#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/eval/confusion_matrix.h"
#include "mvcnet/model/fusenet.h"

namespace mvcnet::train {

// Labels 1..K (argmax of the finest scores + 1) of rgb [B,3,H,W], depth [B,1,H,W]: [B,H,W].
torch::Tensor predict_labels(model::FuseNet& net, const torch::Tensor& rgb,
                             const torch::Tensor& depth);

// The keyframes of `dataset` (at most `limit`, 0 = all), in batches, in eval mode
// without gradients (the network's training mode is restored afterwards). Sharded over
// `ranks` processes: rank r takes the keyframes i with i % ranks == r (the sum of the
// ranks' matrices is the whole set's).
eval::ConfusionMatrix validate_keyframes(model::FuseNet& net, const data::SequenceDataset& dataset,
                                         int64_t limit, int64_t batch, const torch::Device& device,
                                         int64_t rank = 0, int64_t ranks = 1);

}  // namespace mvcnet::train
