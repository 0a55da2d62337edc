// Dense RGB-D odometry of one TUM-layout recording (docs/tools.md, "mvcnet-track").
#include <spdlog/spdlog.h>

#include <filesystem>

#include "mvcnet/config/config.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/pose/odometry_config.h"
#include "mvcnet/pose/track_dataset.h"
#include "tool_cli.h"

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool("mvcnet-track",
                         "Dense RGB-D odometry: keyframe sequence files, trajectory, evaluation");
  auto& app = tool.app();
  mvcnet::pose::TrackDatasetOptions o;
  app.add_option("--tum", o.dataset,
                 "folder in the TUM layout (TUM RGB-D, mvcnet-synth or mvcnet-prepare-nyu scene)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--camera", o.camera_file,
                 "camera.yaml (fx fy cx cy width height depth_scale) instead of TUM/camera.yaml")
      ->check(CLI::ExistingFile);
  auto* list = app.add_option("--keyframes", o.keyframes_file,
                              "keyframe timestamps (first field of each line)")
                   ->check(CLI::ExistingFile);
  app.add_option("--keyframe-every", o.keyframe_every, "a keyframe every K frames (from K/2)")
      ->excludes(list)
      ->check(CLI::PositiveNumber);
  int radius = -1;
  app.add_option("--radius", radius,
                 "frames kept on either side of a keyframe (default: tracker.radius, 15)")
      ->check(CLI::Range(-1, 1000000));
  std::string config_file;
  std::vector<std::string> overrides;
  app.add_option("--config", config_file, "YAML with a 'tracker' section (configs/track.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides,
                 "override a config key, e.g. tracker.odometry.levels=4 (repeatable)");
  bool evaluate = false;
  std::string groundtruth;
  app.add_flag("--evaluate", evaluate,
               "score the trajectory against TUM/groundtruth.txt: RPE, ATE and a plot");
  app.add_option("--groundtruth", groundtruth,
                 "another ground-truth trajectory (TUM format) to score against (implies "
                 "--evaluate)")
      ->check(CLI::ExistingFile);
  tool.add_threads();
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  tool.apply_threads();
  o.progress = tool.progress();
  return tool.run([&] {
    auto config = config_file.empty() ? mvcnet::config::Config::empty("--set")
                                      : mvcnet::config::Config::load(config_file);
    for (const auto& a : overrides) config.set(a);
    o.tracker = mvcnet::pose::read_tracker_options(config.root().section("tracker"));
    config.check_all_read();
    mvcnet::io::record_resolved_config(config.to_yaml());
    if (radius >= 0) o.tracker.radius = radius;
    if (!groundtruth.empty()) {
      o.evaluate = groundtruth;
    } else if (evaluate) {
      o.evaluate = (std::filesystem::path(o.dataset) / "groundtruth.txt").string();
      if (!std::filesystem::is_regular_file(o.evaluate))
        throw mvcnet::cli::UsageError("--evaluate: " + o.dataset +
                                      " has no groundtruth.txt; name one with --groundtruth FILE");
    }
    std::vector<mvcnet::io::InputPath> inputs{{o.dataset, "--tum"}};
    if (!o.keyframes_file.empty()) inputs.push_back({o.keyframes_file, "--keyframes"});
    if (!groundtruth.empty()) inputs.push_back({groundtruth, "--groundtruth"});
    if (!o.camera_file.empty()) inputs.push_back({o.camera_file, "--camera"});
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
    return 0;
  });
}
