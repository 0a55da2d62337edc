// Forward + backward of the custom ops against the same computation in stock ATen,
// in one binary and one run, plus the machine's copy bandwidth as the memory bound.
// Usage: mvcnet_bench_ops [--threads N] [--reps N] [--json FILE]
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/autograd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "../reference/aten_reference.h"
#include "mvcnet_ops/composite_on_cpu.h"
#include "mvcnet_ops/ops.h"

namespace {

double median_seconds(const std::function<void()>& fn, int reps) {
  fn();  // warm-up: page faults, allocator, thread pool
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto a = std::chrono::steady_clock::now();
    fn();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// One op timed on the CPU kernels and on the composite path (what other devices run).
struct CompositeRow {
  std::string op;
  double kernel_s, composite_s;
};

CompositeRow kernel_vs_composite(const std::string& op, const std::function<void()>& fn, int reps) {
  mvcnet::ops::set_composite_on_cpu(false);
  const double kernel = median_seconds(fn, reps);
  mvcnet::ops::set_composite_on_cpu(true);
  const double composite = median_seconds(fn, reps);
  mvcnet::ops::set_composite_on_cpu(false);
  return {op, kernel, composite};
}

struct Row {
  std::string name;
  double ours_s, aten_s, bytes;
  double min_speedup;  // target: ours at least this much faster than stock ATen
};

constexpr double kMaxTimesMemoryBound = 4.0;  // target for every case

at::Tensor intrinsics(int64_t B, double f, double cx, double cy) {
  auto K = at::zeros({3, 3}, at::kFloat);
  K[0][0] = f, K[1][1] = f, K[0][2] = cx, K[1][2] = cy, K[2][2] = 1;
  return K.expand({B, 3, 3}).contiguous();
}

at::Tensor small_motion(int64_t V) {
  // Poses of a hand-held camera a few frames apart: ~3 deg and ~5 cm.
  std::vector<at::Tensor> Ts;
  for (int64_t v = 0; v < V; ++v) {
    const double a = 0.05 * (v + 1) / V, c = std::cos(a), s = std::sin(a);
    auto T = at::eye(4, at::kFloat);
    T[0][0] = c, T[0][2] = s, T[2][0] = -s, T[2][2] = c;
    T[0][3] = 0.05 * (v + 1) / V, T[1][3] = 0.01;
    Ts.push_back(T);
  }
  return at::stack(Ts);
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, reps = 7;
  std::string json;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc)
      reps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--json") && i + 1 < argc)
      json = argv[++i];
    else {
      std::fprintf(stderr, "usage: %s [--threads N] [--reps N] [--json FILE]\n", argv[0]);
      return 2;
    }
  }
  at::set_num_threads(threads);
  const int64_t V = 6, C = 64, H = 240, W = 320, HW = H * W;
  std::printf("mvcnet ops benchmark: V=%ld C=%ld %ldx%ld float32, %d threads, median of %d\n", V, C,
              W, H, threads, reps);

  // Memory bound: a plain parallel copy of a buffer far larger than the caches.
  auto big = at::rand({64 * 1024 * 1024});  // 256 MiB
  auto dst = at::empty_like(big);
  const double copy_s = median_seconds([&] { dst.copy_(big); }, reps);
  const double bandwidth = 2.0 * big.numel() * 4 / copy_s;  // read + write
  std::printf("copy bandwidth: %.2f GB/s\n", bandwidth / 1e9);

  auto gen = at::detail::createCPUGenerator(1);
  // A smooth indoor-like surface (slanted floor-to-wall depth with bumps); the source
  // views see the same surface, so the occlusion test passes where it should.
  auto us = at::arange(W, at::kFloat).view({1, W}), vs = at::arange(H, at::kFloat).view({H, 1});
  auto surface = 2.0 + 0.8 * vs / H + 0.3 * at::sin(us / 25.0) * at::cos(vs / 30.0);
  auto depth_key = surface.expand({V, 1, H, W}).contiguous();
  auto depth_src = depth_key.clone();
  auto T = small_motion(V);
  auto K = intrinsics(V, 262.5, 159.5, 119.5);
  auto src = at::randn({V, C, H, W}, gen).set_requires_grad(true);
  auto grad_out = at::randn({V, C, H, W}, gen);

  std::vector<Row> rows;
  auto warp = [&](bool ours) {
    if (src.grad().defined()) src.mutable_grad().reset();
    at::Tensor out;
    if (ours) {
      auto [grid, valid] = mvcnet::ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
      out = mvcnet::ops::warp_bilinear(src, grid, valid);
    } else {
      auto [grid, valid] =
          mvcnet::reference::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
      out = mvcnet::reference::warp_bilinear(src, grid, valid);
    }
    out.backward(grad_out);
  };
  // Bytes that must move: depths in, grid and mask out and back in, features in and
  // out, incoming gradient in, feature gradient out.
  const double warp_bytes = V * HW * (4.0 + 4 + 8 + 1) + V * HW * (8.0 + 1) + 4.0 * V * C * HW * 4;
  rows.push_back({"depth_warp_grid + warp_bilinear fwd+bwd",
                  median_seconds([&] { warp(true); }, reps),
                  median_seconds([&] { warp(false); }, reps), warp_bytes, 3.0});

  // Where the time of the warping goes, for each implementation.
  {
    at::NoGradGuard no_grad;
    auto [g_ours, v_ours] = mvcnet::ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
    auto [g_ref, v_ref] =
        mvcnet::reference::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
    auto s = src.detach();
    const std::array<bool, 2> mask{true, false};
    std::printf("\nwarping components (ms)         ours     ATen\n");
    std::printf(
        "  grid                      %8.1f %8.1f\n",
        1e3 * median_seconds(
                  [&] { mvcnet::ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05); },
                  reps),
        1e3 * median_seconds(
                  [&] {
                    mvcnet::reference::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
                  },
                  reps));
    std::printf(
        "  sample forward            %8.1f %8.1f\n",
        1e3 * median_seconds([&] { mvcnet::ops::warp_bilinear(s, g_ours, v_ours); }, reps),
        1e3 * median_seconds([&] { mvcnet::reference::warp_bilinear(s, g_ref, v_ref); }, reps));
    static auto ours_bwd = c10::Dispatcher::singleton()
                               .findSchemaOrThrow("mvcnet::_warp_bilinear_backward", "")
                               .typed<std::tuple<at::Tensor, at::Tensor>(
                                   const at::Tensor&, const at::Tensor&, const at::Tensor&,
                                   const at::Tensor&, std::array<bool, 2>)>();
    std::printf(
        "  sample backward (src)     %8.1f %8.1f\n",
        1e3 * median_seconds([&] { ours_bwd.call(grad_out, s, g_ours, v_ours, mask); }, reps),
        1e3 *
            median_seconds(
                [&] { at::grid_sampler_2d_backward(grad_out, s, g_ref, 0, 0, true, mask); }, reps));
  }

  auto feats = at::randn({V, 1, C, H, W}, gen).set_requires_grad(true);
  // The masks a real MaxPool batch has: where each view's warp into the keyframe is valid.
  auto fvalid = std::get<1>(mvcnet::ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05))
                    .unsqueeze(1);
  auto grad_pooled = at::randn({1, C, H, W}, gen);
  auto pool = [&](bool ours) {
    if (feats.grad().defined()) feats.mutable_grad().reset();
    auto pooled = ours ? std::get<0>(mvcnet::ops::view_max_pool(feats, fvalid))
                       : std::get<0>(mvcnet::reference::view_max_pool(feats, fvalid));
    pooled.backward(grad_pooled);
  };
  // Forward: V feature maps and masks in, pooled values and int64 indices out.
  // Backward: gradient and indices in, V gradient maps out.
  const double pool_bytes =
      V * C * HW * 4.0 + V * HW + C * HW * (4.0 + 8) + C * HW * (4.0 + 8) + V * C * HW * 4.0;
  rows.push_back({"view_max_pool fwd+bwd", median_seconds([&] { pool(true); }, reps),
                  median_seconds([&] { pool(false); }, reps), pool_bytes, 2.0});

  // Every op and backward op, CPU kernels against the composite implementation.
  std::vector<CompositeRow> composite_rows;
  {
    at::NoGradGuard no_grad;
    mvcnet::ops::set_composite_on_cpu(false);
    auto [grid, valid] = mvcnet::ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
    auto s = src.detach();
    auto out = mvcnet::ops::warp_bilinear(s, grid, valid);
    auto [coarse, coarse_valid] = mvcnet::ops::pool_grid(grid, valid, 2);
    auto f = feats.detach();
    auto [pooled, index] = mvcnet::ops::view_max_pool(f, fvalid);
    auto labels = at::randint(0, 14, {V, H, W}, gen);
    auto call = [](const char* name) {
      return c10::Dispatcher::singleton().findSchemaOrThrow(name, "");
    };
    static auto warp_bwd = call("mvcnet::_warp_bilinear_backward")
                               .typed<std::tuple<at::Tensor, at::Tensor>(
                                   const at::Tensor&, const at::Tensor&, const at::Tensor&,
                                   const at::Tensor&, std::array<bool, 2>)>();
    static auto pool_bwd =
        call("mvcnet::_pool_grid_backward")
            .typed<at::Tensor(const at::Tensor&, const at::Tensor&, int64_t, int64_t, int64_t)>();
    static auto max_bwd = call("mvcnet::_view_max_pool_backward")
                              .typed<at::Tensor(const at::Tensor&, const at::Tensor&, int64_t)>();
    const std::array<bool, 2> both{true, true};
    composite_rows = {
        kernel_vs_composite(
            "depth_warp_grid (with occlusion)",
            [&] { mvcnet::ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05); }, reps),
        kernel_vs_composite(
            "warp_bilinear", [&] { mvcnet::ops::warp_bilinear(s, grid, valid); }, reps),
        kernel_vs_composite(
            "_warp_bilinear_backward (src, grid)",
            [&] { warp_bwd.call(grad_out, s, grid, valid, both); }, reps),
        kernel_vs_composite(
            "pool_grid (factor 2)", [&] { mvcnet::ops::pool_grid(grid, valid, 2); }, reps),
        kernel_vs_composite(
            "_pool_grid_backward", [&] { pool_bwd.call(coarse, coarse_valid, H, W, 2); }, reps),
        kernel_vs_composite(
            "view_max_pool", [&] { mvcnet::ops::view_max_pool(f, fvalid); }, reps),
        kernel_vs_composite(
            "_view_max_pool_backward", [&] { max_bwd.call(grad_pooled, index, V); }, reps),
        kernel_vs_composite(
            "stochastic_label_pool (factor 8)",
            [&] { mvcnet::ops::stochastic_label_pool(labels, 8, 0, 1); }, reps),
    };
    (void)out;
    (void)pooled;
  }
  // The same ops on channels-last (NHWC) inputs, which the kernels take without a layout
  // copy (issue 15), against NCHW. Target: NHWC no slower.
  struct LayoutRow {
    std::string op;
    double nchw_s, nhwc_s;
  };
  std::vector<LayoutRow> layout_rows;
  {
    at::NoGradGuard no_grad;
    constexpr auto kNhwc = at::MemoryFormat::ChannelsLast;
    auto [grid, valid] = mvcnet::ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
    auto s = src.detach();
    auto s_cl = s.contiguous(kNhwc), g_cl = grad_out.contiguous(kNhwc);
    auto f = feats.detach();
    auto f_cl = at::empty({V, 1, H, W, C}).permute({0, 1, 4, 2, 3}).copy_(f);
    auto index = std::get<1>(mvcnet::ops::view_max_pool(f, fvalid));
    auto index_cl = std::get<1>(mvcnet::ops::view_max_pool(f_cl, fvalid));
    auto gp_cl = grad_pooled.contiguous(kNhwc);
    static auto warp_bwd = c10::Dispatcher::singleton()
                               .findSchemaOrThrow("mvcnet::_warp_bilinear_backward", "")
                               .typed<std::tuple<at::Tensor, at::Tensor>(
                                   const at::Tensor&, const at::Tensor&, const at::Tensor&,
                                   const at::Tensor&, std::array<bool, 2>)>();
    static auto max_bwd = c10::Dispatcher::singleton()
                              .findSchemaOrThrow("mvcnet::_view_max_pool_backward", "")
                              .typed<at::Tensor(const at::Tensor&, const at::Tensor&, int64_t)>();
    const std::array<bool, 2> both{true, true};
    auto row = [&](const char* op, const std::function<void()>& nchw,
                   const std::function<void()>& nhwc) {
      layout_rows.push_back({op, median_seconds(nchw, reps), median_seconds(nhwc, reps)});
    };
    row(
        "warp_bilinear", [&] { mvcnet::ops::warp_bilinear(s, grid, valid); },
        [&] { mvcnet::ops::warp_bilinear(s_cl, grid, valid); });
    row(
        "_warp_bilinear_backward (src, grid)",
        [&] { warp_bwd.call(grad_out, s, grid, valid, both); },
        [&] { warp_bwd.call(g_cl, s_cl, grid, valid, both); });
    row(
        "view_max_pool", [&] { mvcnet::ops::view_max_pool(f, fvalid); },
        [&] { mvcnet::ops::view_max_pool(f_cl, fvalid); });
    row(
        "_view_max_pool_backward", [&] { max_bwd.call(grad_pooled, index, V); },
        [&] { max_bwd.call(gp_cl, index_cl, V); });
  }
  std::printf("\n%-42s %10s %10s %10s\n", "op (CPU kernels)", "NCHW ms", "NHWC ms", "NHWC/NCHW");
  for (const auto& r : layout_rows)
    std::printf("%-42s %10.1f %10.1f %9.2fx\n", r.op.c_str(), r.nchw_s * 1e3, r.nhwc_s * 1e3,
                r.nhwc_s / r.nchw_s);

  std::printf("\n%-42s %12s %14s %8s\n", "op (CPU)", "kernels ms", "composite ms", "ratio");
  for (const auto& r : composite_rows)
    std::printf("%-42s %12.1f %14.1f %7.1fx\n", r.op.c_str(), r.kernel_s * 1e3, r.composite_s * 1e3,
                r.composite_s / r.kernel_s);

  std::printf("\n%-42s %10s %10s %8s %10s %12s\n", "case", "ours ms", "ATen ms", "speedup",
              "ours GB/s", "x mem bound");
  for (const auto& r : rows) {
    const double bound_s = r.bytes / bandwidth;
    std::printf("%-42s %10.1f %10.1f %7.2fx %10.2f %11.2fx\n", r.name.c_str(), r.ours_s * 1e3,
                r.aten_s * 1e3, r.aten_s / r.ours_s, r.bytes / r.ours_s / 1e9, r.ours_s / bound_s);
  }
  bool all_met = true;
  for (const auto& r : rows) {
    const bool fast = r.aten_s / r.ours_s >= r.min_speedup;
    const bool bound = r.ours_s / (r.bytes / bandwidth) <= kMaxTimesMemoryBound;
    all_met = all_met && fast && bound;
    std::printf("target %-42s >= %.0fx ATen: %s, <= %.0fx memory bound: %s\n", r.name.c_str(),
                r.min_speedup, fast ? "met" : "MISSED", kMaxTimesMemoryBound,
                bound ? "met" : "MISSED");
  }
  const char* mmap_env = std::getenv("MALLOC_MMAP_THRESHOLD_");
  std::printf("allocator: %s\n", mmap_env ? "MALLOC_MMAP_THRESHOLD_ set (freed memory reused)"
                                          : "glibc default (large tensors are fresh mmaps)");
  if (!json.empty()) {
    std::ofstream f(json + ".tmp");
    f << "{\n  \"threads\": " << threads
      << ",\n  \"allocator_reuse\": " << (mmap_env ? "true" : "false")
      << ",\n  \"targets_met\": " << (all_met ? "true" : "false")
      << ",\n  \"copy_bandwidth_gbps\": " << bandwidth / 1e9 << ",\n  \"cases\": [\n";
    for (size_t i = 0; i < rows.size(); ++i) {
      const auto& r = rows[i];
      f << "    {\"name\": \"" << r.name << "\", \"ours_ms\": " << r.ours_s * 1e3
        << ", \"aten_ms\": " << r.aten_s * 1e3 << ", \"speedup\": " << r.aten_s / r.ours_s
        << ", \"bytes\": " << r.bytes
        << ", \"times_memory_bound\": " << r.ours_s / (r.bytes / bandwidth) << "}"
        << (i + 1 < rows.size() ? "," : "") << "\n";
    }
    f << "  ],\n  \"kernels_vs_composite\": [\n";
    for (size_t i = 0; i < composite_rows.size(); ++i) {
      const auto& r = composite_rows[i];
      f << "    {\"op\": \"" << r.op << "\", \"kernels_ms\": " << r.kernel_s * 1e3
        << ", \"composite_ms\": " << r.composite_s * 1e3 << "}"
        << (i + 1 < composite_rows.size() ? "," : "") << "\n";
    }
    f << "  ],\n  \"nhwc_vs_nchw\": [\n";
    for (size_t i = 0; i < layout_rows.size(); ++i) {
      const auto& r = layout_rows[i];
      f << "    {\"op\": \"" << r.op << "\", \"nchw_ms\": " << r.nchw_s * 1e3
        << ", \"nhwc_ms\": " << r.nhwc_s * 1e3 << "}" << (i + 1 < layout_rows.size() ? "," : "")
        << "\n";
    }
    f << "  ]\n}\n";
    f.close();
    std::rename((json + ".tmp").c_str(), json.c_str());
  }
  return 0;
}
