// Synchronised batch normalisation (torch.nn.SyncBatchNorm's rule): in training, the
// batch statistics are those of the union of every replica's batch, and backward sums
// the matching gradient terms across the replicas, so N replicas of n images normalise
// and differentiate exactly as one process with N*n images. The module's parameters and
// running statistics are an ordinary BatchNorm2d's (checkpoints, export and eval mode
// are unchanged).
#pragma once

#include <torch/nn/modules/batchnorm.h>

#include "mvcnet/model/replica_group.h"

namespace mvcnet::model {

// bn's normalisation of x [N,C,H,W] with the statistics of all replicas' batches;
// updates bn's running mean and (unbiased) variance with them, as BatchNorm2d does.
torch::Tensor sync_batch_norm(const torch::Tensor& x, torch::nn::BatchNorm2dImpl& bn,
                              ReplicaGroup& replicas);

}  // namespace mvcnet::model
