// Training from a YAML config (docs/tools.md, "mvcnet-train"). Several processes:
// --nproc N on this machine, or under torchrun / the same environment variables on
// several machines (docs/nyu_gpu.md).
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>

#include "mvcnet/config/config.h"
#include "mvcnet/dist/environment.h"
#include "mvcnet/dist/launcher.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/model/heap_reuse.h"
#include "mvcnet/train/trainer.h"
#include "tool_cli.h"

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool("mvcnet-train",
                         "Train FuseNet / MVCNet from a YAML config (configs/*.yaml)");
  auto& app = tool.app();
  std::string config_file, out;
  std::vector<std::string> overrides;
  mvcnet::train::TrainOptions o;
  app.add_option("--config", config_file, "YAML config (configs/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides, "override a config key, e.g. train.lr=0.01 (repeatable)");
  app.add_option("--out", out, "the run folder (as --set run.output=DIR; default: runs/<name>)");
  app.add_flag("--resume", o.resume,
               "continue the run in the run folder from checkpoints/last.pt (exactly; only "
               "train.iterations may change)");
  app.add_option("--stop-after", o.stop_after,
                 "stop after N iterations in this process, with a checkpoint (time-limited jobs)")
      ->check(CLI::PositiveNumber);
  int nproc = 1;
  app.add_option("--nproc", nproc,
                 "data-parallel over N processes on this machine (threads per process: "
                 "--threads, else cores / N); logs in the run folder's logs/rank*.log")
      ->check(CLI::Range(1, 1024));
  tool.add_threads("CPU threads per process (as --set train.threads=N; 0: cores / processes)");
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  o.progress = tool.progress();
  mvcnet::model::reuse_freed_heap_memory();
  mvcnet::train::TrainConfig config;
  mvcnet::dist::Environment env;
  if (const int code = tool.run([&] {
        auto c = mvcnet::config::Config::load(config_file);
        for (const auto& a : overrides) c.set(a);
        if (!out.empty()) {
          // A YAML single-quoted scalar: any path, read back as the text it is.
          std::string quoted = "'";
          for (const char ch : out) quoted += ch == '\'' ? std::string("''") : std::string(1, ch);
          c.set("run.output=" + quoted + "'");
        }
        if (tool.threads() > 0) c.set("train.threads=" + std::to_string(tool.threads()));
        config = mvcnet::train::read_train_config(c.root());
        c.check_all_read();
        o.config_yaml = c.to_yaml();
        mvcnet::io::record_resolved_config(o.config_yaml);
        try {
          env = mvcnet::dist::read_environment();
        } catch (const std::exception& e) {
          throw mvcnet::cli::UsageError(e.what());
        }
        return 0;
      }))
    return code == mvcnet::cli::kFailed ? mvcnet::cli::kUsage : code;  // all config errors here
  if (nproc > 1) {
    if (std::getenv("RANK")) {
      spdlog::error(
          "--nproc {}: this process is already rank {} of {} (RANK is set): under "
          "torchrun, leave --nproc out",
          nproc, env.rank, env.world_size);
      return mvcnet::cli::kUsage;
    }
    mvcnet::dist::LaunchOptions l;
    l.nproc = nproc;
    l.arguments = mvcnet::dist::arguments_without(argc, argv, "--nproc");
    l.log_dir = (std::filesystem::path(config.output) / "logs").string();
    l.append_logs = o.resume;
    try {
      // The ranks' checks of the run folder, before the launcher writes logs/ into it.
      mvcnet::train::check_run_folder(config, o.resume);
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return mvcnet::cli::kUsage;
    }
    return tool.run([&] { return mvcnet::dist::launch_local(l); });
  }
  if (env.distributed())
    spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [rank " + std::to_string(env.rank) +
                        "] [%^%l%$] %v");
  return tool.run([&] {
    try {
      const auto r = mvcnet::train::train(config, o);
      if (env.rank != 0) return 0;
      if (r.finished && r.best_miou >= 0)
        spdlog::info(
            "{}: {} iterations in {:.0f} s (stop: {}); best validation mIoU {:.2f}% (iteration "
            "{}); model {}/model.pt",
            config.name, r.iteration, r.seconds, r.stop_reason, 100 * r.best_miou, r.best_iteration,
            config.output);
      else if (r.finished)
        spdlog::info(
            "{}: {} iterations in {:.0f} s (no validation: the last weights); model {}/model.pt",
            config.name, r.iteration, r.seconds, config.output);
      else
        spdlog::info("{}: stopped at iteration {} (checkpoint written); continue with --resume",
                     config.name, r.iteration);
    } catch (const mvcnet::train::TrainingDiverged& e) {
      spdlog::error("{}", e.what());
      return int(mvcnet::cli::kDiverged);
    }
    return 0;
  });
}
