// mvcnet-train --config FILE [--set key=value ...] [--resume] [--stop-after N] [--nproc N]
// Several processes: --nproc N on this machine, or under torchrun / the same
// environment variables on several machines (README, Several processes).
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <filesystem>

#include "mvcnet/config/config.h"
#include "mvcnet/dist/environment.h"
#include "mvcnet/dist/launcher.h"
#include "mvcnet/model/heap_reuse.h"
#include "mvcnet/train/trainer.h"

int main(int argc, char** argv) {
  CLI::App app{"Train FuseNet / MVCNet from a YAML config (configs/*.yaml)"};
  std::string config_file;
  std::vector<std::string> overrides;
  mvcnet::train::TrainOptions o;
  bool no_progress = false;
  app.add_option("--config", config_file, "YAML config (configs/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides, "override a config key, e.g. train.lr=0.01 (repeatable)");
  app.add_flag("--resume", o.resume,
               "continue the run in run.output from checkpoints/last.pt (exactly; only "
               "train.iterations may change)");
  app.add_option("--stop-after", o.stop_after,
                 "stop after N iterations in this process, with a checkpoint (time-limited jobs)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-progress", no_progress, "log lines instead of a progress bar");
  int nproc = 1;
  app.add_option("--nproc", nproc,
                 "data-parallel over N processes on this machine (threads per process: "
                 "train.threads, else cores / N); logs in run.output/logs/rank*.log")
      ->check(CLI::Range(1, 1024));
  CLI11_PARSE(app, argc, argv);
  o.progress = !no_progress;
  mvcnet::model::reuse_freed_heap_memory();
  mvcnet::train::TrainConfig config;
  try {
    auto c = mvcnet::config::Config::load(config_file);
    for (const auto& a : overrides) c.set(a);
    config = mvcnet::train::read_train_config(c.root());
    c.check_all_read();
    o.config_yaml = c.to_yaml();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  mvcnet::dist::Environment env;
  try {
    env = mvcnet::dist::read_environment();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  if (nproc > 1) {
    if (std::getenv("RANK")) {
      spdlog::error(
          "--nproc {}: this process is already rank {} of {} (RANK is set): under "
          "torchrun, leave --nproc out",
          nproc, env.rank, env.world_size);
      return 2;
    }
    mvcnet::dist::LaunchOptions l;
    l.nproc = nproc;
    l.arguments = mvcnet::dist::arguments_without(argc, argv, "--nproc");
    l.log_dir = (std::filesystem::path(config.output) / "logs").string();
    l.append_logs = o.resume;
    try {
      // The ranks' checks of run.output, before the launcher writes logs/ into it.
      mvcnet::train::check_run_folder(config, o.resume);
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 2;
    }
    try {
      return mvcnet::dist::launch_local(l);
    } catch (const std::exception& e) {
      spdlog::error("--nproc {}: {}", nproc, e.what());
      return 1;
    }
  }
  if (env.distributed())
    spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [rank " + std::to_string(env.rank) +
                        "] [%^%l%$] %v");
  try {
    const auto r = mvcnet::train::train(config, o);
    if (env.rank != 0) return 0;
    if (r.finished && r.best_miou >= 0)
      spdlog::info(
          "{}: {} iterations in {:.0f} s (stop: {}); best validation mIoU {:.2f}% (iteration {}); "
          "model {}/model.pt",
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
    return 3;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
