// mvcnet-fuse throughput: keyframes per second with 50 views at 320x240, full width and
// the demo's width, and the share of warping + fusion in network + warping + fusion.
// Usage: mvcnet_bench_fuse [--threads N] [--json FILE]
#include <ATen/Parallel.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "../common/synthetic_world.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/fusion/fuse_sequences.h"
#include "mvcnet/io/json.h"
#include "mvcnet/model/predictor.h"
#include "mvcnet/model/torchscript_export.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace mvcnet;
  int threads = 2;
  std::string json;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--json")) json = argv[i + 1];
  }
  at::set_num_threads(threads);
  auto so = test::world_options(1, 120, 320, 240, /*seed=*/0);
  so.keyframe_every = 60;  // keyframes at 30 and 90, each with more than 50 frames
  so.radius = 60;
  const auto world = test::synthetic_world("bench_fuse", so);
  const fs::path dir = world.parent_path() / (world.filename().string() + "_runs");
  fs::create_directories(dir);
  const auto files = data::SequenceDataset::find_sequence_files({world.string()});

  io::Json rows = io::Json::array();
  std::printf("\n%-28s %10s %12s %12s %12s %14s\n", "model (320x240, 50 views)", "keyframes",
              "keyframes/s", "network s", "fusion s", "fusion share");
  for (const double width : {1.0, 0.25}) {
    torch::manual_seed(0);
    model::ModelInfo info;
    info.options.width = width;
    info.class_names = model::nyu13_class_names();
    model::FuseNet net(info.options);
    net->eval();
    const std::string path = (dir / ("model_" + std::to_string(width) + ".pt")).string();
    model::save_torchscript(net, info, path);
    auto predictor = model::Predictor::load(path);
    fusion::FuseOptions o;
    // Full width: one keyframe (51 forward passes take about a minute on 2 cores).
    o.sequences = width == 1.0 ? std::vector<std::string>{files.front()} : files;
    o.out = (dir / ("out_" + std::to_string(width))).string();
    o.views = 50;
    o.batch = 8;
    o.progress = false;
    const auto s = fusion::fuse_sequences(*predictor, o);
    char name[64];
    std::snprintf(name, sizeof name, "FuseNet-SF3 width %.2f", width);
    std::printf("%-28s %10d %12.3f %12.2f %12.3f %13.2f%%\n", name, s.keyframes,
                s.keyframes_per_s(), s.network_s, s.fusion_s, 100 * s.fusion_share());
    rows.push(io::Json::object()
                  .set("model_width", width)
                  .set("keyframes", s.keyframes)
                  .set("views", s.views_per_keyframe)
                  .set("keyframes_per_s", s.keyframes_per_s())
                  .set("network_s", s.network_s)
                  .set("fusion_s", s.fusion_s)
                  .set("load_s", s.load_s)
                  .set("write_s", s.write_s)
                  .set("fusion_share", s.fusion_share()));
  }
  if (!json.empty()) std::ofstream(json) << rows.dump(2) << "\n";
  fs::remove_all(dir);
  return 0;
}
