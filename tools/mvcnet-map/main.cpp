// mvcnet-map --fused DIR --sequences DIR [DIR ...] --out DIR [--scene NAME] [--evaluate]
//            [--source fused|single] [--config configs/map.yaml] [--set key=value ...]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <omp.h>

#include "mvcnet/io/output_paths.h"
#include "mvcnet/map/build_map.h"

int main(int argc, char** argv) {
  CLI::App app{"The semantic 3D map: fused keyframes integrated into a labelled TSDF mesh"};
  mvcnet::map::BuildMapOptions o;
  app.add_option("--fused", o.fused, "mvcnet-fuse's output folder (run with --probabilities)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--sequences", o.sequences,
                 "sequence files (version 2: with the keyframes' world poses), or folders of "
                 "*/sequences/*.yaml")
      ->required();
  app.add_option("--scene", o.scene, "the scene to map when the sequences hold several");
  app.add_option("--out", o.out, "output folder")->required();
  app.add_flag("--evaluate", o.evaluate,
               "score the map against the keyframes' labels and, on the synthetic world, the true "
               "surface");
  std::string source;
  app.add_option("--source", source, "fused or single (overrides map.source)")
      ->check(CLI::IsMember({"fused", "single"}));
  std::string config_file;
  std::vector<std::string> overrides;
  app.add_option("--config", config_file, "YAML with map, render, evaluate (configs/map.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides, "override a config key, e.g. map.voxel_size=0.01");
  int threads = 0;
  app.add_option("--threads", threads, "CPU threads (default: all)")->check(CLI::Range(0, 4096));
  CLI11_PARSE(app, argc, argv);
  if (threads > 0) omp_set_num_threads(threads);
  try {
    auto config = config_file.empty() ? mvcnet::config::Config::empty("--set")
                                      : mvcnet::config::Config::load(config_file);
    for (const auto& a : overrides) config.set(a);
    o.map = mvcnet::map::read_map_options(config.root());
    config.check_all_read();
    if (!source.empty()) o.map.source = source;
    o.config_yaml = config.to_yaml();
    std::vector<mvcnet::io::InputPath> inputs{{o.fused, "--fused"}};
    for (const auto& s : o.sequences) inputs.push_back({s, "--sequences"});
    if (!config_file.empty()) inputs.push_back({config_file, "--config"});
    const auto lock = mvcnet::io::claim_output_folder(o.out, "--out", "mvcnet-map", inputs);
    const auto s = mvcnet::map::build_map(o);
    spdlog::info("{}: {} keyframes, {} vertices, {} triangles, {:.1f} ms per keyframe, {:.1f} MB",
                 s.scene, s.keyframes, s.vertices, s.triangles, s.ms_per_keyframe, s.bytes / 1e6);
    if (s.evaluated_views)
      spdlog::info("3D labels against the views: accuracy {:.2f} %, mIoU {:.2f} %",
                   100 * s.view_accuracy, 100 * s.view_miou);
    if (s.evaluated_surface)
      spdlog::info(
          "against the true surface: distance mean {:.1f} mm, median {:.1f} mm, completeness "
          "{:.1f} %, label accuracy {:.2f} %, mIoU {:.2f} %",
          1e3 * s.mean_distance, 1e3 * s.median_distance, 100 * s.completeness,
          100 * s.surface_accuracy, 100 * s.surface_miou);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
