#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../reference/aten_reference.h"
#include "double_backward.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;

TEST(ViewMaxPool, HandComputedExample) {
  // 3 views, 1 pixel, 2 channels.
  auto feats = torch::tensor({1.0, 5.0, 3.0, 2.0, 9.0, 7.0}).view({3, 1, 2, 1, 1});
  auto valid = torch::tensor({true, true, false}).view({3, 1, 1, 1});
  auto [pooled, index] = ops::view_max_pool(feats, valid);
  EXPECT_EQ(pooled.flatten()[0].item<float>(), 3.0f);  // view 2 (9) is invalid
  EXPECT_EQ(pooled.flatten()[1].item<float>(), 5.0f);
  EXPECT_EQ(index.flatten()[0].item<int64_t>(), 1);
  EXPECT_EQ(index.flatten()[1].item<int64_t>(), 0);
  auto [p2, i2] = ops::view_max_pool(feats, torch::zeros_like(valid));
  EXPECT_EQ(p2.abs().sum().item<float>(), 0.0f);
  EXPECT_TRUE((i2 == -1).all().item<bool>());
  // A valid view wins even with -inf, ties go to the lowest view.
  auto f3 = torch::tensor({-INFINITY, 4.0f, 4.0f}).view({3, 1, 1, 1, 1});
  auto [p3, i3] = ops::view_max_pool(f3, torch::tensor({true, false, true}).view({3, 1, 1, 1}));
  EXPECT_EQ(i3.item<int64_t>(), 2);
  auto [p4, i4] = ops::view_max_pool(f3, torch::tensor({true, true, true}).view({3, 1, 1, 1}));
  EXPECT_EQ(i4.item<int64_t>(), 1);
  auto [p5, i5] = ops::view_max_pool(f3.slice(0, 0, 1), torch::ones({1, 1, 1, 1}, torch::kBool));
  EXPECT_EQ(i5.item<int64_t>(), 0);
}

TEST(ViewMaxPool, AgreesWithMaskedMaxOfAten) {
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    auto feats = torch::randn({4, 2, 5, 7, 9}).to(dtype);
    auto valid = torch::rand({4, 2, 7, 9}) > 0.4;
    auto [pooled, index] = ops::view_max_pool(feats, valid);
    auto [rp, ri] = reference::view_max_pool(feats, valid);
    EXPECT_TRUE(torch::equal(pooled, rp));
    EXPECT_TRUE(torch::equal(index, ri));
    auto f = feats.clone().set_requires_grad(true), r = feats.clone().set_requires_grad(true);
    auto w = torch::randn_like(rp);
    auto g = torch::autograd::grad({(std::get<0>(ops::view_max_pool(f, valid)) * w).sum()}, {f})[0];
    auto gr = torch::autograd::grad({(std::get<0>(reference::view_max_pool(r, valid)) * w).sum()},
                                    {r})[0];
    EXPECT_TRUE(torch::equal(g, gr));
  }
}

TEST(ViewMaxPool, GradcheckFloat64SendsGradientToTheWinnerOnly) {
  auto feats = torch::randn({3, 2, 2, 3, 4}, torch::kDouble);
  auto valid = torch::rand({3, 2, 3, 4}) > 0.3;
  auto w = torch::randn({2, 2, 3, 4}, torch::kDouble);
  auto loss = [&](const torch::Tensor& f) {
    return (std::get<0>(ops::view_max_pool(f, valid)) * w).sum();
  };
  auto f = feats.clone().set_requires_grad(true);
  auto analytic = torch::autograd::grad({loss(f)}, {f})[0].view(-1);
  auto x = feats.clone();
  auto flat = x.view(-1);
  const double eps = 1e-6;
  for (int64_t i = 0; i < flat.numel(); ++i) {
    const double x0 = flat[i].item<double>();
    flat[i] = x0 + eps;
    const double fp = loss(x).item<double>();
    flat[i] = x0 - eps;
    const double fm = loss(x).item<double>();
    flat[i] = x0;
    EXPECT_NEAR(analytic[i].item<double>(), (fp - fm) / (2 * eps), 1e-6) << "element " << i;
  }
}

TEST(ViewMaxPool, EmptyAndNonContiguousInputs) {
  auto [p, i] =
      ops::view_max_pool(torch::zeros({2, 0, 3, 4, 4}), torch::zeros({2, 0, 4, 4}, torch::kBool));
  EXPECT_EQ(p.sizes(), torch::IntArrayRef({0, 3, 4, 4}));
  auto [p0, i0] =
      ops::view_max_pool(torch::zeros({0, 2, 3, 4, 4}), torch::zeros({0, 2, 4, 4}, torch::kBool));
  EXPECT_TRUE((i0 == -1).all().item<bool>());
  auto feats = torch::randn({2, 3, 4, 5, 6}).transpose(3, 4).contiguous().transpose(3, 4);
  auto valid = torch::rand({2, 3, 5, 6}) > 0.5;
  auto a = ops::view_max_pool(feats, valid), b = ops::view_max_pool(feats.contiguous(), valid);
  EXPECT_TRUE(torch::equal(std::get<0>(a), std::get<0>(b)));
}

// The gradient is linear in the pooled gradient (the winner is piecewise constant in
// feats, as for ATen's max): create_graph records it, so gradient penalties work.
TEST(ViewMaxPool, DoubleBackwardMatchesFiniteDifferencesFloat64) {
  auto feats = torch::randn({3, 2, 2, 3, 4}, torch::kDouble);
  auto valid = torch::rand({3, 2, 3, 4}) > 0.3;
  valid.select(3, 0).select(2, 0).fill_(false);  // pixels no view sees
  const OpOfInputs op = [&](const std::vector<torch::Tensor>& x) {
    return std::get<0>(ops::view_max_pool(x[0], valid));
  };
  expect_create_graph_gives_the_same_gradients(op, {feats},
                                               torch::randn({2, 2, 3, 4}, torch::kDouble));
  expect_gradgrad_matches_finite_differences(op, {feats}, 31);
  // A gradient penalty reaches the parameters upstream of feats.
  auto scale = torch::ones({}, torch::kDouble).requires_grad_(true);
  auto x = feats * scale;
  auto g = torch::autograd::grad({std::get<0>(ops::view_max_pool(x, valid)).square().sum()}, {x},
                                 {}, true, /*create_graph=*/true)[0];
  auto d_scale = torch::autograd::grad({g.square().sum()}, {scale})[0];
  const auto pooled = std::get<0>(ops::view_max_pool(feats, valid));
  // g = 2 * scale * feats at the winner: d/d scale of sum(g^2) = 8 * sum(pooled^2).
  EXPECT_NEAR(d_scale.item<double>(), 8 * pooled.square().sum().item<double>(), 1e-9);
}

}  // namespace
}  // namespace mvcnet::test
