// mvcnet-fuse throughput: keyframes per second with 50 views at 320x240, and the share of
// warping + fusion in network + warping + fusion.
// Usage: mvcnet_bench_fuse --width W [--graph frozen|plain] [--alloc reuse|default]
//        [--threads N]
// One case per process (scripts/bench.sh runs them all), because the allocator setting is
// process-wide: "plain, default" is mvcnet-fuse before issue 15 (the export's traced
// graph, glibc's allocator), "frozen, reuse" is mvcnet-fuse as users run it now. Prints
// one JSON line; the page-fault cost is the kernel time and the minor faults of the run.
#include <ATen/Parallel.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "../common/synthetic_world.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/fusion/fuse_sequences.h"
#include "mvcnet/model/heap_reuse.h"
#include "mvcnet/model/predictor.h"
#include "mvcnet/model/torchscript_export.h"

namespace {

struct Usage {
  double system_s;
  long minor_faults;
};

Usage usage() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return {u.ru_stime.tv_sec + 1e-6 * u.ru_stime.tv_usec, u.ru_minflt};
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace mvcnet;
  int threads = 2;
  double width = 1.0;
  std::string graph = "frozen", alloc = "reuse";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--threads")
      threads = std::stoi(v);
    else if (k == "--width")
      width = std::stod(v);
    else if (k == "--graph")
      graph = v;
    else if (k == "--alloc")
      alloc = v;
    else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (alloc == "reuse") model::reuse_freed_heap_memory();
  at::set_num_threads(threads);
  auto so = test::world_options(1, 120, 320, 240, /*seed=*/0);
  so.keyframe_every = 60;  // keyframes at 30 and 90, each with more than 50 frames
  so.radius = 60;
  const auto world = test::synthetic_world("bench_fuse", so);
  const fs::path dir = world.parent_path() / (world.filename().string() + "_runs_" + graph + "_" +
                                              alloc + "_" + std::to_string(width));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto files = data::SequenceDataset::find_sequence_files({world.string()});

  torch::manual_seed(0);
  model::ModelInfo info;
  info.options.width = width;
  info.class_names = model::nyu13_class_names();
  model::FuseNet net(info.options);
  net->eval();
  const std::string path = (dir / "model.pt").string();
  // Before issue 15 the export was the plain graph and mvcnet-fuse ran it as it was.
  model::save_torchscript(net, info, path, model::inference_graph_from_string(graph));
  auto predictor =
      model::Predictor::load(path, torch::kCPU, model::inference_graph_from_string(graph));
  fusion::FuseOptions o;
  // Full width: one keyframe (51 forward passes take 20-60 s on 2 cores).
  o.sequences = width == 1.0 ? std::vector<std::string>{files.front()} : files;
  o.out = (dir / "out").string();
  o.views = 50;
  o.batch = 8;
  o.progress = false;
  // Warm-up, as in the peer (the graph executor's profiling runs, first allocations), then
  // the network alone on batches of 8 views, the number the peer prints beside it.
  double network_per_view = 0;
  {
    const auto rgb = torch::rand({o.batch, 3, info.height, info.width});
    const auto d = 2.0 + torch::rand({o.batch, 1, info.height, info.width});
    predictor->scores(rgb, d);
    predictor->scores(rgb.slice(0, 0, 1), d.slice(0, 0, 1));
    predictor->scores(rgb, d);
    constexpr int kReps = 3;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < kReps; ++i) predictor->scores(rgb, d);
    network_per_view =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
        (kReps * o.batch);
  }
  const Usage before = usage();
  const auto s = fusion::fuse_sequences(*predictor, o);
  const Usage after = usage();
  std::printf(
      "{\"case\": \"mvcnet-fuse\", \"graph\": \"%s\", \"alloc\": \"%s\", \"width\": %.2f, "
      "\"threads\": %d, \"keyframes\": %d, \"views\": %.1f, \"keyframes_per_s\": %.4f, "
      "\"network_s\": %.2f, \"fusion_s\": %.3f, \"load_s\": %.3f, \"write_s\": %.3f, "
      "\"fusion_share\": %.4f, \"system_s\": %.2f, \"minor_faults\": %ld, "
      "\"network_s_per_view\": %.4f}\n",
      graph.c_str(), alloc.c_str(), width, threads, s.keyframes, s.views_per_keyframe,
      s.keyframes_per_s(), s.network_s, s.fusion_s, s.load_s, s.write_s, s.fusion_share(),
      after.system_s - before.system_s, after.minor_faults - before.minor_faults, network_per_view);
  fs::remove_all(dir);
  return 0;
}
