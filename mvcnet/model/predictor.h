// A trained model for inference, from either file mvcnet-train writes: a TorchScript
// export (model.pt) or a checkpoint (checkpoints/*.pt).
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <memory>
#include <string>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/model_info.h"

namespace mvcnet::model {

class Predictor {
 public:
  // Errors name the file: missing, neither kind, or a TorchScript module without the
  // attributes mvcnet-export writes.
  static std::unique_ptr<Predictor> load(const std::string& path,
                                         const torch::Device& device = torch::kCPU);
  virtual ~Predictor() = default;
  // Finest-scale class scores [B,K,H,W] of rgb [B,3,H,W] in [0,1], depth [B,1,H,W] metres,
  // at info().height x info().width, on device(); eval mode, no gradients.
  virtual torch::Tensor scores(const torch::Tensor& rgb, const torch::Tensor& depth) = 0;
  const ModelInfo& info() const { return info_; }
  const std::string& kind() const { return kind_; }        // "torchscript" or "checkpoint"
  const torch::Device& device() const { return device_; }  // where the network runs

 protected:
  ModelInfo info_;
  std::string kind_;
  torch::Device device_{torch::kCPU};
};

}  // namespace mvcnet::model
