// Bayesian multi-view fusion of a model's predictions into keyframes, on one or several
// processes (--nproc, or under torchrun: keyframes split over the ranks); docs/tools.md,
// "mvcnet-fuse".
#include <ATen/Parallel.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "mvcnet/dist/environment.h"
#include "mvcnet/dist/launcher.h"
#include "mvcnet/fusion/fuse_sequences.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/heap_reuse.h"
#include "tool_cli.h"

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool("mvcnet-fuse",
                         "Bayesian multi-view fusion of a model's predictions into keyframes");
  auto& app = tool.app();
  std::string model, device = "cpu", graph = "frozen";
  mvcnet::fusion::FuseOptions o;
  app.add_option("--model", model, "model.pt (TorchScript, mvcnet-export) or a checkpoint")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--sequences", o.sequences, "folders of */sequences/*.yaml, or sequence files")
      ->required()
      ->check(CLI::ExistingPath);
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--split", o.split, "only the scenes of this split (splits.yaml, e.g. test)");
  app.add_option("--scene", o.scene, "only this scene");
  app.add_option("--views", o.views, "frames fused into each keyframe, sampled uniformly")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--batch", o.batch, "views per network call")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--probabilities", o.probabilities, "also write the fused probabilities (.npy)");
  app.add_option("--device", device, "cpu, cuda, cuda:1, mps, ... (network, warping and fusion)")
      ->capture_default_str();
  app.add_option("--graph", graph,
                 "frozen: BatchNorm folded, channels-last constants (fastest); plain: the "
                 "model's own graph, or the C++ module for a checkpoint")
      ->capture_default_str()
      ->check(CLI::IsMember({"frozen", "plain"}));
  tool.add_threads("CPU threads per process (0: the cores, shared among the processes)");
  int nproc = 1;
  double timeout_s = 300;
  app.add_option("--nproc", nproc,
                 "split the keyframes over N processes on this machine (logs in OUT/logs/)")
      ->check(CLI::Range(1, 1024));
  app.add_option("--dist-timeout", timeout_s,
                 "several processes: seconds to wait for another rank before failing")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 604800.0));
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  mvcnet::model::reuse_freed_heap_memory();
  return tool.run([&] {
    const auto env = mvcnet::dist::read_environment();
    if (nproc > 1) {
      if (std::getenv("RANK"))
        throw mvcnet::cli::UsageError("--nproc " + std::to_string(nproc) +
                                      ": this process is already a rank (RANK is set): under "
                                      "torchrun, leave --nproc out");
      mvcnet::dist::LaunchOptions l;
      l.nproc = nproc;
      l.arguments = mvcnet::dist::arguments_without(argc, argv, "--nproc");
      l.log_dir = (std::filesystem::path(o.out) / "logs").string();
      // Rank 0's checks of --out, before the launcher writes logs/ into it.
      std::vector<mvcnet::io::InputPath> inputs;
      for (const auto& s : o.sequences) inputs.push_back({s, "--sequences"});
      inputs.push_back({model, "--model"});
      mvcnet::io::check_output_folder(o.out, "--out", "mvcnet-fuse", inputs, {"logs"});
      return mvcnet::dist::launch_local(l);
    }
    at::set_num_threads(mvcnet::dist::threads_per_process(tool.threads(), env));
    if (env.distributed()) {
      spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [rank " + std::to_string(env.rank) +
                          "] [%^%l%$] %v");
      o.world = mvcnet::dist::World::join(env, {"gloo", timeout_s});
    }
    c10::Device where(c10::kCPU);
    try {
      where = mvcnet::model::parse_device(device);
    } catch (const std::invalid_argument& e) {
      throw mvcnet::cli::UsageError(std::string("--device: ") + e.what());
    }
    o.model = model;
    auto predictor = mvcnet::model::Predictor::load(
        model, where, mvcnet::model::inference_graph_from_string(graph));
    const auto s = mvcnet::fusion::fuse_sequences(*predictor, o);
    if (env.rank == 0)
      spdlog::info(
          "{} keyframes, {:.1f} views each: {:.2f} keyframes/s (network {:.1f} s, warping + "
          "fusion {:.2f} s = {:.1f}%, loading {:.1f} s); predictions in {}",
          s.keyframes, s.views_per_keyframe, s.keyframes_per_s(), s.network_s, s.fusion_s,
          100 * s.fusion_share(), s.load_s, o.out);
    return 0;
  });
}
