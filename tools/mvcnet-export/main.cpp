// mvcnet-export --checkpoint CKPT --out model.pt [--plain]: TorchScript module for C++
// (torch::jit::load) and Python (torch.jit.load after loading libmvcnet_ops); frozen for
// inference unless --plain (trainable, movable with .to()). Exports are float32, whatever
// train.dtype was.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "mvcnet/io/output_paths.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/torchscript_export.h"

namespace {
constexpr const char* kTool = "mvcnet-export";
}

int main(int argc, char** argv) {
  CLI::App app{"Export a trained MVCNet/FuseNet checkpoint as a TorchScript module"};
  std::string checkpoint, out;
  app.add_option("--checkpoint", checkpoint, "checkpoint written by mvcnet-train")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", out,
                 "TorchScript file to write (e.g. model.pt): a new file or an earlier "
                 "mvcnet-export output, outside any tool's output folder")
      ->required();
  bool plain = false;
  app.add_flag("--plain", plain,
               "parameters as attributes (fine-tuning, .to(device)) instead of the frozen "
               "inference graph");
  CLI11_PARSE(app, argc, argv);
  try {
    const bool replacing = mvcnet::io::check_output_file(
        out, "--out", {{checkpoint, "--checkpoint"}},
        [](const std::string& p) { return mvcnet::model::is_export_written_by(p, kTool); });
    auto [net, info] = mvcnet::model::load_model_checkpoint(checkpoint);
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
    if (replacing) spdlog::info("{}: replacing this tool's earlier export", out);
    mvcnet::model::save_torchscript(net, info, out, graph, kTool);
    spdlog::info("wrote {}", out);
  } catch (const c10::Error& e) {
    spdlog::error("{}", e.what_without_backtrace());
    return 1;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
