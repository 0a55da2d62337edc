#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../reference/aten_reference.h"
#include "double_backward.h"
#include "mvcnet_ops/ops.h"
#include "test_scenes.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;
using torch::indexing::Slice;

torch::Tensor random_grid(int64_t B, int64_t H, int64_t W, torch::Generator& gen,
                          torch::Dtype dtype) {
  // Slightly beyond [-1, 1] so that border taps and outside points are exercised.
  return (torch::rand({B, H, W, 2}, gen, torch::kDouble) * 2.2 - 1.1).to(dtype);
}

TEST(WarpBilinear, IdentityWarpReproducesTheSourceOnInteriorPixels) {
  const int64_t H = 15, W = 20;
  auto gen = at::detail::createCPUGenerator(1);
  auto src = torch::rand({2, 5, H, W}, gen);
  auto K = intrinsics(2, 18, 18, 9.5, 7);
  auto depth = random_depth(2, H, W, gen, 0.0);
  auto [grid, valid] = ops::depth_warp_grid(depth, torch::eye(4).expand({2, 4, 4}), K, K, H, W);
  auto out = ops::warp_bilinear(src, grid, valid);
  auto inner = Slice(1, -1);
  EXPECT_TRUE(torch::allclose(out.index({Slice(), Slice(), inner, inner}),
                              src.index({Slice(), Slice(), inner, inner}), 1e-5, 1e-6));
}

TEST(WarpBilinear, FrontoParallelShiftMovesTheImageByFxTOverZ) {
  const int64_t H = 12, W = 24;
  const double fx = 20, Z = 2, t = 0.3;  // shift = 3 px
  auto src = torch::arange(W, torch::kDouble).view({1, 1, 1, W}).expand({1, 2, H, W}).contiguous();
  auto K = intrinsics(1, fx, 20, 11.5, 5.5, torch::kDouble);
  auto [grid, valid] = ops::depth_warp_grid(torch::full({1, 1, H, W}, Z, torch::kDouble),
                                            rigid(0, 0, 1, 0, t, 0, 0).unsqueeze(0), K, K, H, W);
  auto out = ops::warp_bilinear(src, grid, valid);
  for (int64_t u = 0; u + 3 < W; ++u) EXPECT_NEAR(out[0][1][4][u].item<double>(), u + 3.0, 1e-9);
  for (int64_t u = W - 3; u < W; ++u) EXPECT_EQ(out[0][1][4][u].item<double>(), 0.0);
}

TEST(WarpBilinear, EqualsGridSamplerOnValidPixelsAndZeroElsewhere) {
  auto gen = at::detail::createCPUGenerator(2);
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    auto src = torch::randn({3, 7, 9, 13}, gen).to(dtype);
    auto grid = random_grid(3, 11, 10, gen, dtype);
    auto valid = torch::rand({3, 11, 10}, gen) > 0.2;
    auto out = ops::warp_bilinear(src, grid, valid);
    auto ref = reference::warp_bilinear(src, grid, valid);
    EXPECT_TRUE(torch::allclose(out, ref, 1e-5, 1e-5)) << (out - ref).abs().max();
    EXPECT_EQ(out.masked_select(~valid.unsqueeze(1).expand_as(out)).abs().sum().item<double>(), 0);
  }
}

TEST(WarpBilinear, GradientsMatchGridSamplerBackward) {
  auto gen = at::detail::createCPUGenerator(3);
  auto src = torch::randn({2, 4, 8, 9}, gen).set_requires_grad(true);
  auto grid = random_grid(2, 6, 7, gen, torch::kFloat).set_requires_grad(true);
  auto valid = torch::rand({2, 6, 7}, gen) > 0.3;
  auto w = torch::randn({2, 4, 6, 7}, gen);
  auto [gs, gg] = [&] {
    auto g = torch::autograd::grad({(ops::warp_bilinear(src, grid, valid) * w).sum()}, {src, grid});
    return std::make_pair(g[0], g[1]);
  }();
  auto r =
      torch::autograd::grad({(reference::warp_bilinear(src, grid, valid) * w).sum()}, {src, grid});
  EXPECT_TRUE(torch::allclose(gs, r[0], 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(gg, r[1], 1e-4, 1e-5)) << (gg - r[1]).abs().max();
}

TEST(WarpBilinear, GradcheckFloat64SrcAndGrid) {
  auto gen = at::detail::createCPUGenerator(4);
  auto src = torch::randn({2, 3, 5, 6}, gen, torch::kDouble);
  // Keep samples away from integer pixel positions, where bilinear interpolation has
  // a kink and finite differences are meaningless.
  auto grid = random_grid(2, 4, 5, gen, torch::kDouble);
  auto valid = torch::rand({2, 4, 5}, gen) > 0.2;
  auto w = torch::randn({2, 3, 4, 5}, gen, torch::kDouble);
  auto loss = [&](const torch::Tensor& s, const torch::Tensor& g) {
    return (ops::warp_bilinear(s, g, valid) * w).sum();
  };
  auto s = src.clone().set_requires_grad(true), g = grid.clone().set_requires_grad(true);
  auto analytic = torch::autograd::grad({loss(s, g)}, {s, g});
  const double eps = 1e-6;
  for (int which = 0; which < 2; ++which) {
    auto x = (which == 0 ? src : grid).clone();
    auto flat = x.view(-1);
    auto numeric = torch::zeros_like(flat);
    for (int64_t i = 0; i < flat.numel(); ++i) {
      const double x0 = flat[i].item<double>();
      flat[i] = x0 + eps;
      const double fp = (which == 0 ? loss(x, grid) : loss(src, x)).item<double>();
      flat[i] = x0 - eps;
      const double fm = (which == 0 ? loss(x, grid) : loss(src, x)).item<double>();
      flat[i] = x0;
      numeric[i] = (fp - fm) / (2 * eps);
    }
    EXPECT_TRUE(torch::allclose(analytic[which].view(-1), numeric, 1e-6, 1e-6))
        << (which == 0 ? "src" : "grid") << " max error "
        << (analytic[which].view(-1) - numeric).abs().max();
  }
}

TEST(WarpBilinear, EmptyBatchAndNonContiguousInputs) {
  auto out = ops::warp_bilinear(torch::zeros({0, 3, 4, 5}), torch::zeros({0, 2, 2, 2}),
                                torch::zeros({0, 2, 2}, torch::kBool));
  EXPECT_EQ(out.sizes(), torch::IntArrayRef({0, 3, 2, 2}));
  auto gen = at::detail::createCPUGenerator(5);
  auto src = torch::randn({2, 6, 5, 3}, gen).permute({0, 3, 1, 2});  // [2,3,6,5] non-contiguous
  auto grid = random_grid(2, 5, 4, gen, torch::kFloat).transpose(1, 2);
  auto valid = (torch::rand({2, 5, 4}, gen) > 0.1).transpose(1, 2);
  ASSERT_FALSE(src.is_contiguous());
  EXPECT_TRUE(
      torch::equal(ops::warp_bilinear(src, grid, valid),
                   ops::warp_bilinear(src.contiguous(), grid.contiguous(), valid.contiguous())));
}

// With a grid that does not require grad (a depth_warp_grid output, the usual case), the
// gradient w.r.t. src is linear in the output gradient and create_graph records it.
TEST(WarpBilinear, DoubleBackwardWithRespectToSrcMatchesFiniteDifferencesFloat64) {
  auto gen = at::detail::createCPUGenerator(6);
  const auto src = torch::randn({2, 2, 4, 5}, gen, torch::kDouble);
  const auto grid = random_grid(2, 3, 4, gen, torch::kDouble);
  const auto valid = torch::rand({2, 3, 4}, gen) > 0.2;
  const OpOfInputs op = [&](const std::vector<torch::Tensor>& x) {
    return ops::warp_bilinear(x[0], grid, valid);
  };
  expect_create_graph_gives_the_same_gradients(op, {src},
                                               torch::randn({2, 2, 3, 4}, gen, torch::kDouble));
  expect_gradgrad_matches_finite_differences(op, {src}, 61);
}

// Through the grid, the second derivatives are not implemented: differentiating either
// gradient w.r.t. anything that depends on the grid raises, naming the op, instead of
// silently contributing nothing; first-order gradients under create_graph are unchanged.
TEST(WarpBilinear, DoubleBackwardThroughTheGridRaisesNamingTheOp) {
  auto gen = at::detail::createCPUGenerator(7);
  const auto src = torch::randn({1, 2, 4, 5}, gen, torch::kDouble);
  const auto grid = random_grid(1, 3, 4, gen, torch::kDouble);
  const auto valid = torch::rand({1, 3, 4}, gen) > 0.2;
  const OpOfInputs op = [&](const std::vector<torch::Tensor>& x) {
    return ops::warp_bilinear(x[0], x[1], valid);
  };
  const auto w = torch::randn({1, 2, 3, 4}, gen, torch::kDouble);
  expect_create_graph_gives_the_same_gradients(op, {src, grid}, w);
  const std::vector<std::string> message{"mvcnet::warp_bilinear",
                                         "double backward (create_graph=True) is not supported"};
  auto s = src.clone().requires_grad_(true), g = grid.clone().requires_grad_(true);
  auto weight = w.clone().requires_grad_(true);  // stands for whatever precedes the op
  auto grads = first_order_grads(op, {s, g}, weight, true);
  // A gradient penalty on either gradient.
  expect_error_naming([&] { grads[0].square().sum().backward({}, /*retain_graph=*/true); },
                      message);
  expect_error_naming([&] { grads[1].square().sum().backward({}, /*retain_graph=*/true); },
                      message);
  expect_error_naming(
      [&] { torch::autograd::grad({grads[0].sum()}, {g}, {}, /*retain_graph=*/true); }, message);
  // Not through the grid: d grad_src / d grad_out works although grid requires grad.
  const auto d_weight = torch::autograd::grad({grads[0].sum()}, {weight})[0];
  EXPECT_TRUE(torch::allclose(d_weight, ops::warp_bilinear(torch::ones_like(src), grid, valid)));
}

}  // namespace
}  // namespace mvcnet::test
