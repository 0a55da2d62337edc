// mvcnet-track --tum DIR [--keyframes LIST | --keyframe-every K] [--radius N] --out DIR
//              [--evaluate GROUNDTRUTH] [--config configs/track.yaml] [--set key=value ...]
#include <ATen/Parallel.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <thread>

#include "mvcnet/io/output_paths.h"
#include "mvcnet/pose/odometry_config.h"
#include "mvcnet/pose/track_dataset.h"

int main(int argc, char** argv) {
  CLI::App app{"Dense RGB-D odometry: keyframe sequence files, trajectory, evaluation"};
  mvcnet::pose::TrackDatasetOptions o;
  int threads = 0;
  app.add_option("--tum", o.dataset,
                 "folder in the TUM layout (TUM RGB-D, mvcnet-synth or mvcnet-prepare-nyu scene)")
      ->required()
      ->check(CLI::ExistingDirectory);
  auto* list = app.add_option("--keyframes", o.keyframes_file,
                              "keyframe timestamps (first field of each line)")
                   ->check(CLI::ExistingFile);
  app.add_option("--keyframe-every", o.keyframe_every, "a keyframe every K frames")
      ->excludes(list)
      ->check(CLI::PositiveNumber);
  int radius = -1;
  app.add_option("--radius", radius,
                 "frames tracked on either side of a keyframe (overrides tracker.radius)")
      ->check(CLI::NonNegativeNumber);
  std::string config_file;
  std::vector<std::string> overrides;
  app.add_option("--config", config_file, "YAML with a 'tracker' section (configs/track.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides, "override a config key, e.g. tracker.odometry.levels=4");
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--evaluate", o.evaluate, "ground truth (TUM format): RPE, ATE and a plot")
      ->check(CLI::ExistingFile);
  app.add_option("--threads", threads, "CPU threads (default: all)")->check(CLI::Range(0, 4096));
  CLI11_PARSE(app, argc, argv);
  at::set_num_threads(threads > 0 ? threads
                                  : int(std::max(1u, std::thread::hardware_concurrency())));
  try {
    auto config = config_file.empty() ? mvcnet::config::Config::empty("--set")
                                      : mvcnet::config::Config::load(config_file);
    for (const auto& a : overrides) config.set(a);
    o.tracker = mvcnet::pose::read_tracker_options(config.root().section("tracker"));
    config.check_all_read();
    if (radius >= 0) o.tracker.radius = radius;
    std::vector<mvcnet::io::InputPath> inputs{{o.dataset, "--tum"}};
    if (!o.keyframes_file.empty()) inputs.push_back({o.keyframes_file, "--keyframes"});
    if (!o.evaluate.empty()) inputs.push_back({o.evaluate, "--evaluate"});
    if (!config_file.empty()) inputs.push_back({config_file, "--config"});
    const auto lock = mvcnet::io::claim_output_folder(o.out, "--out", "mvcnet-track", inputs);
    const auto s = mvcnet::pose::track_dataset(o);
    spdlog::info("{} frames, {} keyframes, {} frames tracked, {} failed, {:.1f} ms per frame pair",
                 s.frames, s.keyframes, s.tracked, s.failed, s.ms_per_pair);
    auto log_scores = [](const char* which, const mvcnet::pose::TrajectoryScores& e) {
      spdlog::info(
          "{}: RPE per frame {:.2f} mm / {:.3f} deg, per second {:.1f} mm / {:.2f} deg, ATE {:.1f} "
          "mm (keyframes {:.1f} mm)",
          which, 1e3 * e.rpe_frame_t, e.rpe_frame_r_deg, 1e3 * e.rpe_second_t, e.rpe_second_r_deg,
          1e3 * e.ate, 1e3 * e.keyframe_ate);
    };
    if (!o.evaluate.empty()) {
      log_scores("chained", s.chained);
      if (s.graph) log_scores("pose graph", s.optimised);
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
