#include "mvcnet/model/predictor.h"

#include <filesystem>
#include <stdexcept>

#include "mvcnet/model/device.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/torchscript_export.h"

namespace mvcnet::model {
namespace {

class CheckpointPredictor : public Predictor {
 public:
  CheckpointPredictor(FuseNet net, ModelInfo info, const torch::Device& device)
      : net_(std::move(net)) {
    device_ = device;
    info_ = std::move(info);
    kind_ = "checkpoint";
    net_->to(device_);
    net_->eval();
  }
  torch::Tensor scores(const torch::Tensor& rgb, const torch::Tensor& depth) override {
    torch::NoGradGuard no_grad;
    return net_->forward(rgb.to(device_), depth.to(device_)).scores.back();
  }

 private:
  FuseNet net_;
};

class ScriptPredictor : public Predictor {
 public:
  // `known`: a checkpoint's full ModelInfo (an export carries only part of it).
  ScriptPredictor(torch::jit::Module m, const std::string& path, const torch::Device& device,
                  InferenceGraph graph, std::string kind, const ModelInfo* known = nullptr)
      : module_(std::move(m)) {
    device_ = device;
    kind_ = std::move(kind);
    try {
      auto& o = info_.options;
      o.num_classes = module_.attr("num_classes").toInt();
      for (const auto& n : module_.attr("class_names").toList())
        info_.class_names.push_back(static_cast<c10::IValue>(n).toStringRef());
      info_.height = module_.attr("height").toInt();
      info_.width = module_.attr("width").toInt();
      info_.occlusion_tol = module_.attr("occlusion_tol").toDouble();
      info_.variant = module_.attr("variant").toStringRef();
      o.max_depth = module_.attr("max_depth").toDouble();
      o.depth_normalization =
          depth_normalization_from_string(module_.attr("depth_normalization").toStringRef());
    } catch (const c10::Error& e) {
      throw std::runtime_error(path +
                               ": a TorchScript module without mvcnet-export's attributes (" +
                               e.what_without_backtrace() + ")");
    }
    if (known) info_ = *known;
    try {
      info_.validate();  // class names against num_classes, sizes, variant
    } catch (const std::exception& e) {
      throw std::runtime_error(path + ": its model info is inconsistent: " + e.what());
    }
    if (!is_frozen(module_)) {
      module_.to(device_);
      module_.eval();
      if (graph == InferenceGraph::frozen) try {
          module_ = freeze_for_inference(module_);
        } catch (const c10::Error& e) {
          throw std::runtime_error(path + ": freezing the model for inference failed (" +
                                   e.what_without_backtrace() +
                                   "); --graph plain runs it unfrozen");
        }
    }
    graph_ = is_frozen(module_) ? InferenceGraph::frozen : InferenceGraph::plain;
  }
  torch::Tensor scores(const torch::Tensor& rgb, const torch::Tensor& depth) override {
    torch::NoGradGuard no_grad;
    return module_.forward({rgb.to(device_), depth.to(device_)}).toTensor();
  }

 private:
  torch::jit::Module module_;
};

}  // namespace

std::unique_ptr<Predictor> Predictor::load(const std::string& path, const torch::Device& device,
                                           InferenceGraph graph) {
  // Both kinds are TorchScript-format archives; a checkpoint has mvcnet's info keys.
  {
    auto a = open_archive(path);  // on the CPU: a TorchScript file is only probed here
    c10::IValue version;
    if (a.try_read("info.format_version", version)) {
      auto [net, info] = read_model(a, path);
      move_to(*net, torch::kCPU, torch::kFloat);  // a float64 run's checkpoint predicts in float32
      if (graph == InferenceGraph::plain)
        return std::make_unique<CheckpointPredictor>(net, info, device);
      net->eval();
      return std::make_unique<ScriptPredictor>(export_torchscript(net, info), path, device, graph,
                                               "checkpoint", &info);
    }
  }
  torch::jit::Module m;
  try {
    m = torch::jit::load(path, device);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": not a TorchScript model (" + e.what_without_backtrace() +
                             ")");
  }
  return std::make_unique<ScriptPredictor>(std::move(m), path, device, graph, "torchscript");
}

}  // namespace mvcnet::model
