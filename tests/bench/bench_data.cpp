// mvcnet-synth frames/s (320x240 and 640x480) and the loader's multi-view batches/s
// at 320x240, against what a full-width training step consumes.
// Usage: mvcnet_bench_data [--threads N] [--step-seconds S] [--json FILE]
#include <ATen/Parallel.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "../common/synthetic_world.h"
#include "mvcnet/data/batch_loader.h"

int main(int argc, char** argv) {
  int threads = 2;
  double step_seconds = 16.0;  // measured full-width multi-view step (docs/benchmarks.md, Training step)
  std::string json;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--threads"))
      threads = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--step-seconds"))
      step_seconds = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--json"))
      json = argv[i + 1];
  }
  at::set_num_threads(threads);
  namespace fs = std::filesystem;
  using namespace mvcnet;
  const fs::path base = fs::temp_directory_path() / "mvcnet_bench_data";
  fs::remove_all(base);
  auto synth = [&](int W, int H, int frames) {
    auto o = test::world_options(2, frames, W, H, /*seed=*/0);
    o.out = (base / (std::to_string(W) + "x" + std::to_string(H))).string();
    const auto s = data::synth::write_dataset(o);
    return s.frames / s.seconds;
  };
  const double fps320 = synth(320, 240, 90), fps640 = synth(640, 480, 30);
  std::printf(
      "mvcnet-synth (render + PNG write), %d threads: %.1f frames/s at 320x240, %.1f at 640x480\n",
      threads, fps320, fps640);

  data::SequenceDataset ds(
      data::SequenceDataset::find_sequence_files({(base / "320x240").string()}), 320, 240);
  data::FrameSampler sampler(ds, {2, 2, 10, 10, 5, 0});
  data::BatchLoader loader(ds, sampler, {threads, 8, false, {}, 0});
  loader.next();  // warm-up
  const int n = 20;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) loader.next();
  const double bps =
      n / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double needed = 1.0 / step_seconds;
  std::printf(
      "loader, %d workers: %.1f multi-view batches/s (2 x (1 + 2) views at 320x240); a full-width "
      "training step consumes %.3f/s: %.0fx (target >= 5x)\n",
      threads, bps, needed, bps / needed);
  if (!json.empty()) {
    std::ofstream f(json);
    f << "{\"synth_fps_320x240\": " << fps320 << ", \"synth_fps_640x480\": " << fps640
      << ", \"loader_batches_per_s\": " << bps << ", \"training_batches_per_s\": " << needed
      << "}\n";
  }
  fs::remove_all(base);
  return 0;
}
