#include "mvcnet/model/inference_graph.h"

#include <stdexcept>

#include "mvcnet/model/torchscript_export.h"

namespace mvcnet::model {

InferenceGraph inference_graph_from_string(const std::string& text) {
  if (text == "frozen") return InferenceGraph::frozen;
  if (text == "plain") return InferenceGraph::plain;
  throw std::invalid_argument("'" + text + "' is not an inference graph (frozen, plain)");
}

std::string to_string(InferenceGraph graph) {
  return graph == InferenceGraph::frozen ? "frozen" : "plain";
}

const std::vector<std::string>& exported_members() {
  static const std::vector<std::string> members{
      "class_names",   "num_classes",         "height",    "width",         "input_rgb_mean",
      "input_rgb_std", "depth_normalization", "max_depth", "occlusion_tol", "variant"};
  return members;
}

bool is_frozen(const torch::jit::Module& module) {
  return !module.hasattr("training") && module.parameters().size() == 0;
}

torch::jit::Module freeze_for_inference(const torch::jit::Module& plain) {
  if (is_frozen(plain)) return plain;
  torch::jit::Module copy = plain.deepcopy();
  copy.eval();
  {
    torch::NoGradGuard no_grad;
    for (const auto& p : copy.named_parameters())
      if (p.value.dim() == 4) p.value.set_data(p.value.contiguous(at::MemoryFormat::ChannelsLast));
  }
  auto frozen = torch::jit::freeze(copy, exported_members(), /*optimize_numerics=*/true);
  define_fuse(frozen);
  return frozen;
}

}  // namespace mvcnet::model
