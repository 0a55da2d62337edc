// A trained model for inference, from either file mvcnet-train writes: a TorchScript
// export (model.pt) or a checkpoint (checkpoints/*.pt).
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <memory>
#include <string>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/inference_graph.h"
#include "mvcnet/model/model_info.h"

namespace mvcnet::model {

class Predictor {
 public:
  // Errors name the file: missing, neither kind, or a TorchScript module without the
  // attributes mvcnet-export writes. `graph` frozen: a checkpoint or plain export is
  // frozen on `device` at load (inference_graph.h); plain: a checkpoint runs the C++
  // module, an export its own graph (a frozen file stays frozen).
  static std::unique_ptr<Predictor> load(const std::string& path,
                                         const torch::Device& device = torch::kCPU,
                                         InferenceGraph graph = InferenceGraph::frozen);
  virtual ~Predictor() = default;
  // Finest-scale class scores [B,K,H,W] of rgb [B,3,H,W] in [0,1], depth [B,1,H,W] metres,
  // at info().height x info().width, on device(); eval mode, no gradients. In the graph's
  // memory format: channels-last from the frozen graph (its convolutions are), which the
  // custom ops take as it is.
  virtual torch::Tensor scores(const torch::Tensor& rgb, const torch::Tensor& depth) = 0;
  const ModelInfo& info() const { return info_; }
  const std::string& kind() const { return kind_; }        // "torchscript" or "checkpoint"
  InferenceGraph graph() const { return graph_; }          // the graph that runs
  const torch::Device& device() const { return device_; }  // where the network runs

 protected:
  ModelInfo info_;
  std::string kind_;
  InferenceGraph graph_ = InferenceGraph::plain;
  torch::Device device_{torch::kCPU};
};

}  // namespace mvcnet::model
