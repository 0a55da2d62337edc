// Float32 drift of data-parallel training (docs/distributed.md): 10 SGD steps of
// 2 processes x 3 images against 1 process x 6 images, in float32, beside the peer that
// shows what float32 alone does, 1 process with 2 threads against 1 thread. Measured,
// not asserted (the tests assert the float64 equivalence, Variants/TwoRanksOfThree.*):
// a sum over 3 + 3 images is not the sum over 6, and training amplifies that rounding.
// Runs build/bin/mvcnet-train as child processes on a synthetic world of its own.
// Usage: mvcnet_bench_dist_drift --bin DIR [--json FILE] [--variants mono,maxpool]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../common/synthetic_world.h"
#include "mvcnet/model/model_checkpoint.h"

namespace fs = std::filesystem;
using namespace mvcnet;

namespace {

// The test's config (tests/train/distributed_training_test.cpp): a global batch of 6
// images, dropout off, synchronised batch norm, the paper's learning rate, 10 steps.
fs::path config_file(const fs::path& out, const fs::path& world, const std::string& variant,
                     int threads) {
  const bool multi = variant != "mono";
  const fs::path file = out.string() + ".yaml";
  std::ofstream(file) << "base: " << MVCNET_SOURCE_DIR << "/configs/base.yaml\n"
                      << "run: {name: drift, output: " << out.string() << "}\n"
                      << "model: {variant: " << variant << ", width: 0.0625, dropout: 0, "
                      << "sync_bn: true}\n"
                      << "data:\n  width: 64\n  height: 48\n  train: [" << world.string()
                      << "]\n  val: [" << world.string() << "]\n  val_limit: 5\n"
                      << "  sequences_per_batch: " << (multi ? 2 : 6) << "\n"
                      << "  frames_per_sequence: " << (multi ? 2 : 0) << "\n  workers: 1\n"
                      << "train: {iterations: 10, lr: 0.001, log_every: 5, val_every: 5, "
                         "checkpoint_every: 5, threads: "
                      << threads << ", dtype: float32}\n";
  return file;
}

void train(const std::string& bin, const fs::path& config, int nproc) {
  std::string command = bin + "/mvcnet-train --config " + config.string() + " --no-progress";
  if (nproc > 1) command += " --nproc " + std::to_string(nproc);
  command += " > " + config.string() + ".log 2>&1";
  if (std::system(command.c_str()) != 0) {
    std::fprintf(stderr, "failed: %s (see %s.log)\n", command.c_str(), config.string().c_str());
    std::exit(1);
  }
}

struct Difference {
  double largest = 0;  // largest per-tensor relative difference
  std::string where;   // of that tensor
  double overall = 0;  // over all compared tensors together
};

// Over the parameters and buffers training moves (a conv bias before batch norm has zero
// gradient: rounding noise, left out as in the test).
Difference difference(const fs::path& a, const fs::path& b) {
  auto [na, ia] = model::load_model_checkpoint(a.string());
  auto [nb, ib] = model::load_model_checkpoint(b.string());
  Difference d;
  double diff2 = 0, norm2 = 0;
  auto compare = [&](const std::string& key, const torch::Tensor& x, const torch::Tensor& y) {
    const bool before_norm = key.find(".conv") != std::string::npos && key.size() > 5 &&
                             key.compare(key.size() - 5, 5, ".bias") == 0;
    if (before_norm || !x.is_floating_point()) return;
    const auto xd = x.to(torch::kDouble), yd = y.to(torch::kDouble);
    const double e = (xd - yd).norm().item<double>(), n = yd.norm().item<double>();
    diff2 += e * e, norm2 += n * n;
    const double r = e / std::max(n, 1e-30);
    if (r > d.largest) d.largest = r, d.where = key;
  };
  const auto pb = nb->named_parameters();
  for (const auto& p : na->named_parameters()) compare(p.key(), p.value(), pb[p.key()]);
  const auto bb = nb->named_buffers();
  for (const auto& p : na->named_buffers()) compare(p.key(), p.value(), bb[p.key()]);
  d.overall = std::sqrt(diff2 / std::max(norm2, 1e-300));
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  std::string bin, json, variants = "mono,maxpool";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--bin"))
      bin = argv[i + 1];
    else if (!std::strcmp(argv[i], "--json"))
      json = argv[i + 1];
    else if (!std::strcmp(argv[i], "--variants"))
      variants = argv[i + 1];
  }
  if (bin.empty()) {
    std::fprintf(stderr,
                 "usage: mvcnet_bench_dist_drift --bin DIR [--json FILE] [--variants LIST]\n");
    return 2;
  }
  // The test's world: 12 sequences of 64x48 frames, all training sequences.
  auto o = test::world_options(2, 36, 64, 48, /*seed=*/9);
  o.keyframe_every = 6;
  o.radius = 6;
  const fs::path world = test::synthetic_world("dist_drift_world", o);
  const fs::path base = fs::temp_directory_path() / "mvcnet_bench_dist_drift";
  fs::remove_all(base);
  fs::create_directories(base);
  std::ostringstream out;
  out << "{\"cases\": [";
  std::printf("%-8s %-34s %-34s\n", "variant", "2 ranks vs 1 process (largest, all)",
              "peer: 2 threads vs 1 (largest, all)");
  std::istringstream list(variants);
  bool first = true;
  for (std::string variant; std::getline(list, variant, ',');) {
    const auto one = base / (variant + "_one"), two = base / (variant + "_two"),
               peer = base / (variant + "_peer");
    train(bin, config_file(one, world, variant, 1), 1);
    train(bin, config_file(two, world, variant, 1), 2);
    train(bin, config_file(peer, world, variant, 2), 1);
    const auto ranks = difference(one / "checkpoints/last.pt", two / "checkpoints/last.pt");
    const auto threads = difference(one / "checkpoints/last.pt", peer / "checkpoints/last.pt");
    std::printf("%-8s %8.3g (%s), %.3g   %8.3g (%s), %.3g\n", variant.c_str(), ranks.largest,
                ranks.where.c_str(), ranks.overall, threads.largest, threads.where.c_str(),
                threads.overall);
    out << (first ? "" : ", ") << "{\"variant\": \"" << variant
        << "\", \"ranks_largest\": " << ranks.largest << ", \"ranks_largest_tensor\": \""
        << ranks.where << "\", \"ranks_overall\": " << ranks.overall
        << ", \"threads_largest\": " << threads.largest << ", \"threads_largest_tensor\": \""
        << threads.where << "\", \"threads_overall\": " << threads.overall << "}";
    first = false;
  }
  out << "]}\n";
  if (!json.empty()) std::ofstream(json) << out.str();
  fs::remove_all(base);
  return 0;
}
