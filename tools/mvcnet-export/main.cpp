// A trained checkpoint as a TorchScript module for C++ (torch::jit::load) and Python
// (torch.jit.load after loading libmvcnet_ops); frozen for inference unless --plain
// (trainable, movable with .to()). Exports are float32, whatever train.dtype was
// (docs/tools.md, "mvcnet-export").
#include <spdlog/spdlog.h>

#include <filesystem>

#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/torchscript_export.h"
#include "tool_cli.h"

namespace {
constexpr const char* kTool = "mvcnet-export";
}

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool(kTool,
                         "Export a trained MVCNet/FuseNet checkpoint as a TorchScript module");
  auto& app = tool.app();
  std::string checkpoint, out;
  app.add_option("--checkpoint", checkpoint, "checkpoint written by mvcnet-train")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", out, "output folder: OUT/model.pt (TorchScript) and OUT/summary.json")
      ->required();
  bool plain = false;
  app.add_flag("--plain", plain,
               "parameters as attributes (fine-tuning, .to(device)) instead of the frozen "
               "inference graph");
  tool.add_threads();
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  tool.apply_threads();
  return tool.run([&] {
    namespace io = mvcnet::io;
    namespace fs = std::filesystem;
    const std::vector<io::InputPath> inputs{{checkpoint, "--checkpoint"}};
    io::check_output_folder(out, "--out", kTool, inputs);  // refused before anything is read
    auto [net, info] = mvcnet::model::load_model_checkpoint(checkpoint);
    const auto lock = io::claim_output_folder(out, "--out", kTool, inputs);
    const auto dtype = net->parameters().front().scalar_type();
    if (dtype != torch::kFloat) {
      spdlog::info("{}: {} weights (train.dtype), exported as float32", checkpoint,
                   c10::toString(dtype));
      mvcnet::model::move_to(*net, torch::kCPU, torch::kFloat);
    }
    const auto graph =
        plain ? mvcnet::model::InferenceGraph::plain : mvcnet::model::InferenceGraph::frozen;
    spdlog::info("exporting {} ({} classes, width {}, SF{}) at {}x{}, {} graph", checkpoint,
                 info.options.num_classes, info.options.width, info.options.fused_blocks,
                 info.width, info.height, mvcnet::model::to_string(graph));
    const std::string model = (fs::path(out) / "model.pt").string();
    mvcnet::model::save_torchscript(net, info, model, graph, kTool);
    io::write_text_atomically((fs::path(out) / "summary.json").string(),
                              io::Json::object()
                                      .set("tool", kTool)
                                      .set("provenance", io::provenance_json())
                                      .set("checkpoint", fs::absolute(checkpoint).string())
                                      .set("model", "model.pt")
                                      .set("graph", mvcnet::model::to_string(graph))
                                      .set("variant", info.variant)
                                      .set("classes", info.class_names)
                                      .set("width", info.width)
                                      .set("height", info.height)
                                      .dump(2) +
                                  "\n");
    spdlog::info("wrote {}", model);
    return 0;
  });
}
