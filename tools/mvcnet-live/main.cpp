// Online semantic mapping from an RGB-D stream (docs/tools.md, "mvcnet-live";
// docs/live.md).
#include <spdlog/spdlog.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <filesystem>

#include "mvcnet/config/config.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/live/live_pipeline.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/heap_reuse.h"
#include "tool_cli.h"

namespace {
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
extern "C" void on_signal(int signal) {
  // The first signal asks for a clean stop; a second one ends the process at once.
  if (g_stop.exchange(true)) std::_Exit(128 + signal);
  g_signal = signal;
}
}  // namespace

int main(int argc, char** argv) {
  // From the start: a signal while the model loads is a clean stop too (before any frame).
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  mvcnet::cli::Tool tool("mvcnet-live",
                         "Online semantic mapping: an RGB-D stream tracked, segmented, fused and "
                         "mapped while it runs");
  auto& app = tool.app();
  mvcnet::live::LiveOptions o;
  std::string device = "cpu", graph = "frozen";
  app.add_option("--tum", o.source.folder,
                 "the stream: a folder in the TUM layout (rgb.txt, depth.txt, camera.yaml)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--model", o.model, "model.pt (TorchScript, mvcnet-export) or a checkpoint")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--camera", o.source.camera_file,
                 "camera.yaml (fx fy cx cy width height depth_scale) instead of TUM/camera.yaml")
      ->check(CLI::ExistingFile);
  auto* rate = app.add_option("--rate", o.source.rate,
                              "play the folder at this multiple of its timestamps' rate (0: as "
                              "fast as the pipeline takes frames)")
                   ->capture_default_str()
                   ->check(CLI::Range(0.0, 1e6));
  app.add_flag("--follow", o.source.follow,
               "follow a folder a recorder is writing: new rgb.txt / depth.txt lines are picked "
               "up; the end is a file named recording.done (or --idle-timeout)")
      ->excludes(rate);
  app.add_option("--idle-timeout", o.source.idle_timeout,
                 "--follow: seconds without new frames that end the recording")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e9));
  app.add_option("--keyframe-every", o.keyframe_every, "a keyframe every K frames (from K/2)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000000));
  app.add_flag("--deterministic", o.deterministic,
               "process every frame, skip nothing: the trajectory and the TSDF equal "
               "mvcnet-track's (graph off) and mvcnet-map's; with live.view_poses=aligned and "
               "live.fuse_batch=1 every output equals mvcnet-track + mvcnet-fuse --batch 1 + "
               "mvcnet-map byte for byte (docs/live.md)");
  app.add_option(
         "--snapshot-every", o.snapshot_seconds,
         "seconds between map snapshots (map.ply, map.png; 0: none; default live.snapshot_seconds)")
      ->check(CLI::Range(0.0, 1e9));
  app.add_option("--device", device, "cpu, cuda, cuda:1, ... (the network and the fusion)")
      ->capture_default_str();
  app.add_option("--graph", graph, "frozen or plain (as mvcnet-fuse --graph)")
      ->capture_default_str()
      ->check(CLI::IsMember({"frozen", "plain"}));
  std::string config_file;
  std::vector<std::string> overrides;
  app.add_option("--config", config_file,
                 "YAML with live, tracker, map, render sections (configs/live.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides,
                 "override a config key, e.g. live.view_poses=aligned (repeatable)");
  tool.add_threads("OpenMP threads of each stage (0: all cores)");
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  tool.apply_threads();
  mvcnet::model::reuse_freed_heap_memory();
  o.progress = tool.progress();
  o.threads =
      tool.threads() > 0 ? tool.threads() : int(std::max(1u, std::thread::hardware_concurrency()));
  return tool.run([&] {
    const double snapshot_flag = o.snapshot_seconds;
    const bool snapshot_given = app.count("--snapshot-every") > 0;
    auto config = config_file.empty() ? mvcnet::config::Config::empty("--set")
                                      : mvcnet::config::Config::load(config_file);
    for (const auto& a : overrides) config.set(a);
    mvcnet::live::read_live_config(config.root(), o);
    config.check_all_read();
    if (snapshot_given) o.snapshot_seconds = snapshot_flag;
    o.config_yaml = config.to_yaml();
    mvcnet::io::record_resolved_config(o.config_yaml);
    c10::Device where(c10::kCPU);
    try {
      where = mvcnet::model::parse_device(device);
    } catch (const std::invalid_argument& e) {
      throw mvcnet::cli::UsageError(std::string("--device: ") + e.what());
    }
    std::vector<mvcnet::io::InputPath> inputs{{o.source.folder, "--tum"}, {o.model, "--model"}};
    if (!o.source.camera_file.empty()) inputs.push_back({o.source.camera_file, "--camera"});
    if (!config_file.empty()) inputs.push_back({config_file, "--config"});
    o.inputs = inputs;
    for (const auto& [flag, value] : {std::pair<const char*, double>{"--rate", o.source.rate},
                                      {"--idle-timeout", o.source.idle_timeout},
                                      {"--snapshot-every", o.snapshot_seconds}})
      if (!std::isfinite(value))
        throw mvcnet::cli::UsageError(std::string(flag) + ": not a number of seconds");
    if (o.source.rate > 0 && o.source.rate < 1e-3)
      throw mvcnet::cli::UsageError("--rate: 0 (as fast as possible) or from 0.001 up");
    auto predictor = mvcnet::model::Predictor::load(
        o.model, where, mvcnet::model::inference_graph_from_string(graph));
    const auto s = mvcnet::live::run_live(o, *predictor, g_stop);
    if (s->cut && s->frames == 0)
      spdlog::warn("stopped by signal {} before the first frame: nothing tracked", g_signal.load());
    else if (s->cut)
      spdlog::warn(
          "stopped by signal {}: the stream was cut after {} frames; the map so far is in {}",
          g_signal.load(), s->frames, o.out);
    spdlog::info(
        "{} frames tracked in {:.1f} s of stream, {:.1f} s wall: {:.2f}x real time; {} segmented, "
        "{} skipped for labels; {} keyframes ({} labelled); keyframe depth in the map p95 {:.1f} "
        "ms, labels p95 {:.1f} ms; outputs in {}",
        s->frames, s->stream_seconds, s->wall_seconds, s->real_time_factor(), s->segmented,
        s->skipped, s->keyframes, s->keyframes_labelled, s->depth_in_map.percentile(0.95),
        s->labels_in_map.percentile(0.95), o.out);
    return 0;
  });
}
