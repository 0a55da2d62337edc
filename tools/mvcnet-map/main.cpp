// The semantic 3D map of one scene (docs/tools.md, "mvcnet-map").
#include <spdlog/spdlog.h>

#include "mvcnet/config/config.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/map/build_map.h"
#include "tool_cli.h"

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool(
      "mvcnet-map", "The semantic 3D map: fused keyframes integrated into a labelled TSDF mesh");
  auto& app = tool.app();
  mvcnet::map::BuildMapOptions o;
  app.add_option("--fused", o.fused, "mvcnet-fuse's output folder (run with --probabilities)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--sequences", o.sequences,
                 "sequence files (version 2: with the keyframes' world poses), or folders of "
                 "*/sequences/*.yaml")
      ->required();
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--split", o.split, "only the scenes of this split (splits.yaml, e.g. test)");
  app.add_option("--scene", o.scene,
                 "only this scene (without it, several scenes are each mapped into OUT/<scene>/)");
  app.add_flag("--evaluate", o.evaluate,
               "score the map against the keyframes' labels and, on the synthetic world, the true "
               "surface");
  app.add_option("--label-mesh", o.label_mesh,
                 "also label this mesh's vertices from the map: OUT/vertex_labels/<scene>.txt "
                 "(the ScanNet benchmark's format) and OUT/vertex_probabilities/<scene>.npy")
      ->check(CLI::ExistingFile);
  std::string source;
  app.add_flag("--save-map", o.save_volume,
               "also write the map itself, OUT/volume.mvcmap (settings, classes, TSDF and label "
               "blocks, checksum), for --resume");
  app.add_option("--resume", o.resume,
                 "continue this volume.mvcmap: integrate only the keyframes it does not hold "
                 "(one scene; its settings must be the config's)");
  app.add_option("--source", source, "fused or single (default: map.source)")
      ->check(CLI::IsMember({"fused", "single"}));
  std::string config_file;
  std::vector<std::string> overrides;
  app.add_option("--config", config_file, "YAML with map, render, evaluate (configs/map.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", overrides,
                 "override a config key, e.g. map.voxel_size=0.01 (repeatable)");
  tool.add_threads();
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  tool.apply_threads();
  o.progress = tool.progress();
  return tool.run([&] {
    auto config = config_file.empty() ? mvcnet::config::Config::empty("--set")
                                      : mvcnet::config::Config::load(config_file);
    for (const auto& a : overrides) config.set(a);
    o.map = mvcnet::map::read_map_options(config.root());
    config.check_all_read();
    if (!source.empty()) o.map.source = source;
    o.config_yaml = config.to_yaml();
    mvcnet::io::record_resolved_config(o.config_yaml);
    std::vector<mvcnet::io::InputPath> inputs{{o.fused, "--fused"}};
    for (const auto& s : o.sequences) inputs.push_back({s, "--sequences"});
    if (!config_file.empty()) inputs.push_back({config_file, "--config"});
    if (!o.label_mesh.empty()) inputs.push_back({o.label_mesh, "--label-mesh"});
    if (!o.resume.empty()) inputs.push_back({o.resume, "--resume"});
    const auto lock = mvcnet::io::claim_output_folder(o.out, "--out", "mvcnet-map", inputs);
    const auto all = mvcnet::map::build_maps(o);
    for (const auto& s : all.scenes) {
      spdlog::info(
          "{}: {} keyframes{}, {} vertices, {} triangles, {:.1f} ms per keyframe, {:.1f} MB",
          s.scene, s.keyframes,
          s.depth_frames ? " and " + std::to_string(s.depth_frames) + " depth-only frames" : "",
          s.vertices, s.triangles, s.ms_per_keyframe, s.bytes / 1e6);
    }
    const auto& s = all.total;
    if (all.several)
      spdlog::info("{} scenes mapped into {}/<scene>/; across them (summary.json, scores.md):",
                   all.scenes.size(), o.out);
    if (s.evaluated_views)
      spdlog::info("3D labels against the views: accuracy {:.2f} %, mIoU {:.2f} %",
                   100 * s.view_accuracy, 100 * s.view_miou);
    if (s.evaluated_surface)
      spdlog::info(
          "against the true surface: distance mean {:.1f} mm, median {:.1f} mm, completeness "
          "{:.1f} %, label accuracy {:.2f} %, mIoU {:.2f} %",
          1e3 * s.mean_distance, 1e3 * s.median_distance, 100 * s.completeness,
          100 * s.surface_accuracy, 100 * s.surface_miou);
    if (s.evaluated_scanned)
      spdlog::info("completeness of the surface every frame sees: {:.1f} %",
                   100 * s.completeness_scanned);
    if (s.benchmark.evaluated) {
      const auto b = s.benchmark;
      const int64_t n = std::max<int64_t>(1, b.vertices - b.ignored);
      spdlog::info(
          "ScanNet benchmark rules, {} true vertices of {} scenes: the map's mIoU {:.2f} % "
          "({:.1f} % labelled), the keyframe vote's {:.2f} % ({:.1f} % labelled); benchmark.md",
          b.vertices - b.ignored, b.scenes, 100 * b.map().scores.mean_iou,
          100.0 * b.map_labelled / n, 100 * b.vote().scores.mean_iou, 100.0 * b.vote_labelled / n);
    }
    return 0;
  });
}
