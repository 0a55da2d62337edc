#include "mvcnet/model/weight_init.h"

#include <torch/script.h>

#include <map>
#include <stdexcept>

#include "mvcnet/model/inference_graph.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/torchscript_export.h"

namespace mvcnet::model {
namespace {

// A trained file's tensors under the names the network's own would have there.
struct TrainedTensors {
  std::map<std::string, at::Tensor> by_name;
  std::vector<std::string> class_names;
  std::string depth_normalization;  // the input scaling the weights were trained with
  double max_depth = 0;
  bool export_names = false;  // keyed by export_attribute_name, not the dotted names
};

TrainedTensors from_checkpoint(torch::serialize::InputArchive& archive, const std::string& path) {
  auto [trained, info] = read_model(archive, path);
  TrainedTensors t;
  for (const auto& p : trained->named_parameters()) t.by_name[p.key()] = p.value();
  for (const auto& b : trained->named_buffers()) t.by_name[b.key()] = b.value();
  t.class_names = info.class_names;
  t.depth_normalization = to_string(info.options.depth_normalization);
  t.max_depth = info.options.max_depth;
  return t;
}

TrainedTensors from_export(const std::string& path) {
  torch::jit::Module m;
  try {
    m = torch::jit::load(path, torch::kCPU);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": neither a checkpoint nor a TorchScript export (" +
                             e.what_without_backtrace() + ")");
  }
  if (is_frozen(m))
    throw std::runtime_error(
        path +
        ": a frozen export (its weights are folded into the convolutions, "
        "BatchNorm is gone): initialise from the run's checkpoint "
        "(checkpoints/best.pt) or an export written with mvcnet-export --plain");
  for (const char* a : {"class_names", "depth_normalization", "max_depth"})
    if (!m.hasattr(a))
      throw std::runtime_error(path + ": a TorchScript module without mvcnet-export's attribute '" +
                               a + "'");
  TrainedTensors t;
  t.export_names = true;
  for (const auto& p : m.named_parameters(/*recurse=*/false)) t.by_name[p.name] = p.value;
  for (const auto& b : m.named_buffers(/*recurse=*/false)) t.by_name[b.name] = b.value;
  for (const auto& n : m.attr("class_names").toList())
    t.class_names.push_back(static_cast<c10::IValue>(n).toStringRef());
  t.depth_normalization = m.attr("depth_normalization").toStringRef();
  t.max_depth = m.attr("max_depth").toDouble();
  return t;
}

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

int64_t init_weights_from(FuseNet& net, const ModelInfo& info, const std::string& path) {
  TrainedTensors trained;
  {
    auto archive = open_archive(path);
    c10::IValue version;
    trained = archive.try_read("info.format_version", version) ? from_checkpoint(archive, path)
                                                               : from_export(path);
  }
  if (trained.class_names != info.class_names)
    throw std::runtime_error(path + ": trained for the classes [" + joined(trained.class_names) +
                             "], the network being trained has [" + joined(info.class_names) +
                             "] (data.classes)");
  // The depth input's scaling is no tensor, but weights trained on another one see other
  // values (the RGB statistics are buffers: they come with the weights).
  const auto& o = info.options;
  if (trained.depth_normalization != to_string(o.depth_normalization) ||
      trained.max_depth != o.max_depth)
    throw std::runtime_error(
        path + ": trained with depth normalization '" + trained.depth_normalization +
        "', max depth " + std::to_string(trained.max_depth) + "; the network being trained has '" +
        to_string(o.depth_normalization) + "', " + std::to_string(o.max_depth) +
        " (model.depth_normalization, model.max_depth)");
  std::vector<std::pair<at::Tensor, at::Tensor>> copies;  // (destination, source)
  std::map<std::string, bool> used;
  auto check = [&](const std::string& name, const at::Tensor& destination) {
    const std::string key = trained.export_names ? export_attribute_name(name) : name;
    const auto it = trained.by_name.find(key);
    if (it == trained.by_name.end())
      throw std::runtime_error(path + ": has no tensor '" + key +
                               "' (the architecture differs: model.fused_blocks?)");
    if (it->second.sizes() != destination.sizes())
      throw std::runtime_error(path + ": tensor '" + key + "' is " + c10::str(it->second.sizes()) +
                               " in the file, " + c10::str(destination.sizes()) +
                               " in the network being trained (model.width or the classes?)");
    used[key] = true;
    copies.emplace_back(destination, it->second);
  };
  for (const auto& p : net->named_parameters()) check(p.key(), p.value());
  for (const auto& b : net->named_buffers()) check(b.key(), b.value());
  for (const auto& [key, tensor] : trained.by_name)
    if (!used.count(key))
      throw std::runtime_error(path + ": has tensor '" + key +
                               "', which the network being trained lacks (the architecture "
                               "differs: model.fused_blocks?)");
  torch::NoGradGuard no_grad;
  for (auto& [destination, source] : copies) destination.copy_(source);
  return int64_t(copies.size());
}

}  // namespace mvcnet::model
