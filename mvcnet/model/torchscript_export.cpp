#include "mvcnet/model/torchscript_export.h"

#include <torch/csrc/jit/frontend/resolver.h>
#include <torch/csrc/jit/frontend/sugared_value.h>
#include <torch/csrc/jit/frontend/tracer.h>

#include <caffe2/serialize/inline_container.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/zip_integrity.h"

namespace mvcnet::model {
namespace {

// Lets the TorchScript source below say mvcnet.op(...) for torch.ops.mvcnet.op(...)
// and raise RuntimeError.
struct OpsResolver : torch::jit::Resolver {
  std::shared_ptr<torch::jit::SugaredValue> resolveValue(
      const std::string& name, torch::jit::GraphFunction& m,
      const torch::jit::SourceRange& loc) override {
    if (name == "mvcnet") return std::make_shared<torch::jit::BuiltinModule>("mvcnet");
    if (name == "RuntimeError") return std::make_shared<torch::jit::ExceptionValue>(name);
    return torch::jit::nativeResolver()->resolveValue(name, m, loc);
  }
};

// The extra record naming the tool that wrote an export.
constexpr const char* kWriterRecord = "mvcnet_writer";

constexpr const char* kForward = R"JIT(
def forward(self, rgb: Tensor, depth: Tensor) -> Tensor:
    if rgb.size(2) != self.height or rgb.size(3) != self.width:
        raise RuntimeError("mvcnet model: inputs must be " + str(self.height) + "x" + str(self.width) + " (height x width), the resolution the model was exported at")
    return self.scores(rgb, depth)
)JIT";

constexpr const char* kFuse = R"JIT(
def fuse(self, rgb: Tensor, depth: Tensor, T_frame_key: Tensor, K: Tensor) -> Tensor:
    scores = self.forward(rgb, depth)
    n = rgb.size(0)
    if n == 1:
        return scores
    Ks = K.unsqueeze(0).expand(n - 1, 3, 3)
    key_depth = depth[0:1].expand(n - 1, 1, self.height, self.width)
    grid, valid = mvcnet.depth_warp_grid(key_depth, T_frame_key[1:], Ks, Ks, self.height, self.width, depth[1:], self.occlusion_tol)
    warped = mvcnet.warp_bilinear(scores[1:], grid, valid)
    return scores[0:1] + warped.sum(0, keepdim=True)
)JIT";

}  // namespace

std::string export_attribute_name(const std::string& dotted) {
  std::string s = dotted;
  std::replace(s.begin(), s.end(), '.', '_');
  return s;
}

torch::jit::Module export_torchscript(FuseNet& net, const ModelInfo& info) {
  info.validate();
  const bool was_training = net->is_training();
  net->eval();
  torch::jit::Module module("MVCNetModel");
  // The module's tensors are the C++ module's own: the tracer turns every use of them
  // into an attribute read instead of a constant.
  std::unordered_map<const c10::TensorImpl*, std::string> names;
  for (const auto& p : net->named_parameters()) {
    module.register_parameter(export_attribute_name(p.key()), p.value(), false);
    names[p.value().unsafeGetTensorImpl()] = export_attribute_name(p.key());
  }
  for (const auto& b : net->named_buffers()) {
    module.register_buffer(export_attribute_name(b.key()), b.value());
    names[b.value().unsafeGetTensorImpl()] = export_attribute_name(b.key());
  }
  // What nn.Module has and a Module built here does not: eval() and torch.jit.freeze
  // read it.
  module.register_attribute("training", c10::BoolType::get(), false);
  const auto& o = info.options;
  module.register_attribute("class_names", c10::ListType::ofStrings(),
                            c10::List<std::string>(info.class_names));
  module.register_attribute("num_classes", c10::IntType::get(), o.num_classes);
  module.register_attribute("height", c10::IntType::get(), info.height);
  module.register_attribute("width", c10::IntType::get(), info.width);
  module.register_attribute(
      "input_rgb_mean", c10::ListType::ofFloats(),
      c10::List<double>(std::vector<double>(o.rgb_mean.begin(), o.rgb_mean.end())));
  module.register_attribute(
      "input_rgb_std", c10::ListType::ofFloats(),
      c10::List<double>(std::vector<double>(o.rgb_std.begin(), o.rgb_std.end())));
  module.register_attribute("depth_normalization", c10::StringType::get(),
                            to_string(o.depth_normalization));
  module.register_attribute("max_depth", c10::FloatType::get(), o.max_depth);
  module.register_attribute("occlusion_tol", c10::FloatType::get(), info.occlusion_tol);
  module.register_attribute("variant", c10::StringType::get(), info.variant);

  // Example inputs from a generator of their own: exporting leaves the global one alone.
  auto gen = at::detail::createCPUGenerator(0);
  auto rgb = torch::rand({1, 3, info.height, info.width}, gen);
  auto depth = torch::rand({1, 1, info.height, info.width}, gen) * 4 + 0.5;
  auto traced = torch::jit::tracer::trace(
      {rgb, depth},
      [&](torch::jit::Stack inputs) -> torch::jit::Stack {
        torch::NoGradGuard no_grad;
        return {net->forward(inputs[0].toTensor(), inputs[1].toTensor()).scores.back()};
      },
      [&](const torch::autograd::Variable& v) -> std::string {
        auto it = names.find(v.unsafeGetTensorImpl());
        return it == names.end() ? std::string() : it->second;
      },
      /*strict=*/true, /*force_outplace=*/false, &module, {"rgb", "depth"});
  auto graph = traced.first->graph;
  auto fn = module._ivalue()->compilation_unit()->create_function(
      c10::QualifiedName(*module.type()->name(), "scores"), graph);
  module.type()->addMethod(fn);
  module.define(kForward, std::make_shared<OpsResolver>());
  define_fuse(module);
  if (was_training) net->train();
  module.eval();
  return module;
}

void define_fuse(torch::jit::Module& module) {
  module.define(kFuse, std::make_shared<OpsResolver>());
}

void save_torchscript(FuseNet& net, const ModelInfo& info, const std::string& path,
                      InferenceGraph graph, const std::string& writer) {
  for (const auto& p : net->parameters())
    if (p.scalar_type() != torch::kFloat)
      throw std::runtime_error(path + ": exports are float32, the network's weights are " +
                               std::string(c10::toString(p.scalar_type())) +
                               " (convert with model::move_to first); nothing written");
  auto module = export_torchscript(net, info);
  if (graph == InferenceGraph::frozen) module = freeze_for_inference(module);
  std::ostringstream bytes;
  module.save(bytes, {{kWriterRecord, writer}});
  io::write_bytes_atomically(path, bytes.str());
}

bool is_export_written_by(const std::string& path, const std::string& writer) {
  try {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    io::check_zip_integrity(bytes, path);  // LibTorch's reader trusts what it reads
    std::istringstream stream(bytes);
    caffe2::serialize::PyTorchStreamReader reader(&stream);
    const std::string record = std::string("extra/") + kWriterRecord;
    if (!reader.hasRecord(record)) return false;
    const auto [data, size] = reader.getRecord(record);
    return std::string(static_cast<const char*>(data.get()), size) == writer;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace mvcnet::model
