// The AVX2 float32 kernels and the portable ones compute the same thing: compare both
// with each other and with stock ATen, on sizes that exercise every remainder (channels
// not a multiple of the channel block, widths and pixel counts not a multiple of 8,
// sources one pixel wide).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../reference/aten_reference.h"
#include "every_path.h"
#include "mvcnet_cpu/cpu_features.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;

struct SimdMode {
  explicit SimdMode(bool on) : saved(cpu::simd_enabled()) { cpu::set_simd_enabled(on); }
  ~SimdMode() { cpu::set_simd_enabled(saved); }
  bool saved;
};

struct WarpResult {
  torch::Tensor out, grad_src, grad_grid;
};

WarpResult warp_with_grads(const torch::Tensor& src, const torch::Tensor& grid,
                           const torch::Tensor& valid, const torch::Tensor& w, bool ours) {
  auto s = src.clone().set_requires_grad(true), g = grid.clone().set_requires_grad(true);
  auto out = ours ? ops::warp_bilinear(s, g, valid) : reference::warp_bilinear(s, g, valid);
  auto grads = torch::autograd::grad({(out * w).sum()}, {s, g});
  return {out.detach(), grads[0], grads[1]};
}

TEST(SimdPaths, WarpBilinearAgreesWithPortablePathAndAten) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  if (!cpu::simd_available())
    GTEST_SKIP() << "this CPU has no AVX2: only the portable path exists";
  auto gen = at::detail::createCPUGenerator(21);
  const std::vector<std::array<int64_t, 6>> shapes = {// B, C, Hs, Ws, H, W
                                                      {2, 37, 11, 13, 9, 10},
                                                      {1, 16, 8, 8, 8, 8},
                                                      {3, 5, 1, 7, 4, 3},
                                                      {1, 3, 6, 1, 5, 5}};
  for (const auto& [B, C, Hs, Ws, H, W] : shapes) {
    auto src = torch::randn({B, C, Hs, Ws}, gen);
    auto grid = torch::rand({B, H, W, 2}, gen) * 2.4 - 1.2;
    auto valid = torch::rand({B, H, W}, gen) > 0.2;
    auto w = torch::randn({B, C, H, W}, gen);
    WarpResult simd, portable;
    {
      SimdMode on(true);
      simd = warp_with_grads(src, grid, valid, w, true);
    }
    {
      SimdMode off(false);
      portable = warp_with_grads(src, grid, valid, w, true);
    }
    auto ref = warp_with_grads(src, grid, valid, w, false);
    const std::string shape = torch::str(src.sizes(), " -> ", W, "x", H);
    EXPECT_TRUE(torch::allclose(simd.out, ref.out, 1e-5, 1e-5)) << shape;
    EXPECT_TRUE(torch::allclose(portable.out, ref.out, 1e-5, 1e-5)) << shape;
    EXPECT_TRUE(torch::allclose(simd.grad_src, ref.grad_src, 1e-5, 1e-5)) << shape;
    EXPECT_TRUE(torch::allclose(portable.grad_src, ref.grad_src, 1e-5, 1e-5)) << shape;
    EXPECT_TRUE(torch::allclose(simd.grad_grid, ref.grad_grid, 1e-4, 1e-4)) << shape;
  }
}

TEST(SimdPaths, ViewMaxPoolAgreesWithPortablePath) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  if (!cpu::simd_available())
    GTEST_SKIP() << "this CPU has no AVX2: only the portable path exists";
  auto feats = torch::randn({5, 2, 3, 7, 11});
  feats[1][0][0][0][0] = std::nanf("");
  feats[2][1][2][3][3] = -INFINITY;
  auto valid = torch::rand({5, 2, 7, 11}) > 0.4;
  valid[2][1][3][3] = true;
  auto w = torch::randn({2, 3, 7, 11});
  auto run = [&](bool on) {
    SimdMode mode(on);
    auto f = feats.clone().set_requires_grad(true);
    auto [pooled, index] = ops::view_max_pool(f, valid);
    auto g = torch::autograd::grad({(pooled * w).nansum()}, {f})[0];
    return std::make_tuple(pooled.detach(), index, g);
  };
  auto [p1, i1, g1] = run(true);
  auto [p0, i0, g0] = run(false);
  EXPECT_TRUE(torch::equal(i1, i0));
  EXPECT_TRUE(torch::allclose(p1, p0, 0, 0, /*equal_nan*/ true));
  EXPECT_TRUE(torch::allclose(g1, g0, 0, 0, true));
}

}  // namespace
}  // namespace mvcnet::test
