// One training step (forward + backward + SGD with momentum) of FuseNet / MVCNet.
// Usage: mvcnet_bench_train --case mono|augment|bayesian|maxpool [--width W] [--height H]
//        [--image-width W] [--steps N] [--threads N] [--memory-format channels_last|contiguous]
//        [--alloc reuse|default]
// "--memory-format contiguous --alloc reuse" is mvcnet-train as users run it (its
// defaults); "contiguous, default" is the step before issue 15.
// Mono runs 6 single views; the multi-view variants 2 sequences x (1 keyframe + 2
// frames), the same 6 images. Prints one JSON line (images/s, peak memory), so that
// scripts/bench.sh can run every case in a fresh process for a clean peak.
#include <ATen/Parallel.h>
#include <sys/resource.h>
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "mvcnet/model/device.h"
#include "mvcnet/model/heap_reuse.h"
#include "mvcnet/model/mvcnet.h"

namespace {

double rss_mib() {  // current resident set
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * 4096.0 / (1 << 20);
}

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string variant = "mono";
  double width = 1.0;
  int64_t H = 240, W = 320, steps = 2;
  int threads = 2;
  std::string memory_format = "contiguous", alloc = "default";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--case")
      variant = v;
    else if (k == "--width")
      width = std::stod(v);
    else if (k == "--height")
      H = std::stol(v);
    else if (k == "--image-width")
      W = std::stol(v);
    else if (k == "--steps")
      steps = std::stol(v);
    else if (k == "--threads")
      threads = std::stoi(v);
    else if (k == "--memory-format")
      memory_format = v;
    else if (k == "--alloc")
      alloc = v;
    else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (alloc == "reuse") mvcnet::model::reuse_freed_heap_memory();
  at::set_num_threads(threads);
  torch::manual_seed(0);
  using namespace mvcnet;
  model::FuseNetOptions options;
  options.width = width;
  const auto& v = model::variant(variant);
  model::MVCNet net(model::FuseNet(options), v);
  net->train();
  if (memory_format == "channels_last")
    model::set_memory_format(*net, torch::MemoryFormat::ChannelsLast);
  torch::optim::SGD sgd(net->parameters(),
                        torch::optim::SGDOptions(1e-3).momentum(0.9).weight_decay(5e-4));

  const int64_t S = v.needs_frames ? 2 : 6, F = v.needs_frames ? 2 : 0;
  auto K = torch::tensor({0.8 * W, 0.0, (W - 1) / 2.0, 0.0, 0.8 * W, (H - 1) / 2.0, 0.0, 0.0, 1.0},
                         torch::kFloat)
               .view({3, 3});
  auto u = torch::arange(W, torch::kFloat).view({1, 1, 1, W});
  auto r = torch::arange(H, torch::kFloat).view({1, 1, H, 1});
  auto depth = (2.0 + 0.8 * r / H + 0.3 * torch::sin(u / 25.0)).expand({S, 1, H, W}).contiguous();
  data::MultiViewBatch b;
  b.key_rgb = torch::rand({S, 3, H, W});
  b.key_depth = depth;
  b.key_labels = torch::randint(0, 14, {S, H, W}, torch::kLong);
  b.key_K = K.expand({S, 3, 3}).contiguous();
  if (F > 0) {
    b.frame_rgb = torch::rand({S, F, 3, H, W});
    b.frame_depth = depth.unsqueeze(1).repeat({1, F, 1, 1, 1});
    auto T = torch::eye(4).repeat({S, F, 1, 1});
    T.select(3, 3).slice(2, 0, 1).fill_(0.03);
    b.T_frame_key = T;
    b.frame_K = K.expand({S, F, 3, 3}).contiguous();
  }
  const int64_t images = S * (1 + F);

  rusage u0{};
  auto step = [&] {
    sgd.zero_grad();
    auto out = net->forward(b);
    out.loss.backward();
    sgd.step();
  };
  const double rss_before = rss_mib();
  step();  // warm-up: allocations, momentum buffers
  double total = 0;
  getrusage(RUSAGE_SELF, &u0);
  for (int64_t i = 0; i < steps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    step();
    total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double per_step = total / steps;
  rusage u1{};
  getrusage(RUSAGE_SELF, &u1);
  // Kernel time per step: almost all of it zeroing fresh pages (minor faults).
  const double sys_per_step = (u1.ru_stime.tv_sec - u0.ru_stime.tv_sec +
                               1e-6 * (u1.ru_stime.tv_usec - u0.ru_stime.tv_usec)) /
                              steps;
  std::printf(
      "{\"case\": \"%s\", \"memory_format\": \"%s\", \"alloc\": \"%s\", \"width\": %.3f, "
      "\"height\": %ld, \"image_width\": %ld, \"images\": %ld, "
      "\"threads\": %d, \"step_s\": %.3f, \"images_per_s\": %.3f, \"s_per_image\": %.3f, "
      "\"system_s_per_step\": %.3f, \"minor_faults_per_step\": %ld, "
      "\"peak_rss_mib\": %.0f, \"peak_above_model_mib\": %.0f}\n",
      variant.c_str(), memory_format.c_str(), alloc.c_str(), width, H, W, images, threads, per_step,
      images / per_step, per_step / images, sys_per_step, (u1.ru_minflt - u0.ru_minflt) / steps,
      peak_rss_mib(), peak_rss_mib() - rss_before);
  return 0;
}
