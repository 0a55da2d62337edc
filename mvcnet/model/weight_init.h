// Fine-tuning's starting point (train config model.init): a network's weights and
// buffers from a trained model file, checked tensor by tensor against the network being
// trained. Weights only: the optimiser and the schedule start afresh. The stand-in for
// the paper's ImageNet initialisation, which every variant shares (docs/study.md).
#pragma once

#include <string>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/model_info.h"

namespace mvcnet::model {

// `path`: a checkpoint (checkpoints/*.pt of a run, or a model checkpoint) or a plain
// TorchScript export (mvcnet-export --plain). Errors name the file and what differs: a
// tensor's shape (both shapes), a tensor the file lacks or has beyond the network's,
// the class names, the depth input's scaling, or a frozen export (its weights are folded into the convolutions).
// Every tensor is checked before any is copied: after an error `net` is unchanged.
// Returns the number of tensors copied.
int64_t init_weights_from(FuseNet& net, const ModelInfo& info, const std::string& path);

}  // namespace mvcnet::model
