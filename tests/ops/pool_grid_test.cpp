#include <gtest/gtest.h>
#include <torch/torch.h>

#include "double_backward.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;

TEST(PoolGrid, AveragesBlocksOfAKnownGrid) {
  // 4x4 grid whose x = column, y = 10 * row: 2x2 block means are known by hand.
  auto grid = torch::zeros({1, 4, 4, 2}, torch::kDouble);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      grid[0][r][c][0] = c;
      grid[0][r][c][1] = 10 * r;
    }
  auto valid = torch::ones({1, 4, 4}, torch::kBool);
  valid[0][3][3] = false;
  auto [g, v] = ops::pool_grid(grid, valid, 2);
  ASSERT_EQ(g.sizes(), torch::IntArrayRef({1, 2, 2, 2}));
  EXPECT_DOUBLE_EQ(g[0][0][0][0].item<double>(), 0.5);
  EXPECT_DOUBLE_EQ(g[0][0][0][1].item<double>(), 5.0);
  EXPECT_DOUBLE_EQ(g[0][0][1][0].item<double>(), 2.5);
  EXPECT_DOUBLE_EQ(g[0][1][0][1].item<double>(), 25.0);
  EXPECT_TRUE(v[0][0][0].item<bool>() && v[0][0][1].item<bool>() && v[0][1][0].item<bool>());
  EXPECT_FALSE(v[0][1][1].item<bool>());  // one fine cell invalid
  EXPECT_EQ(g[0][1][1][0].item<double>(), -2.0);
}

TEST(PoolGrid, BorderBlocksOfSizesNotDivisibleByTheFactorAverageExistingCells) {
  auto grid = torch::arange(5 * 7 * 2, torch::kDouble).view({1, 5, 7, 2});
  auto valid = torch::ones({1, 5, 7}, torch::kBool);
  auto [g, v] = ops::pool_grid(grid, valid, 3);
  ASSERT_EQ(g.sizes(), torch::IntArrayRef({1, 2, 3, 2}));  // ceil(5/3), ceil(7/3)
  EXPECT_TRUE(v.all().item<bool>());
  // Block (1, 2) covers rows 3..4 and column 6 only.
  const double expected = (grid[0][3][6][0].item<double>() + grid[0][4][6][0].item<double>()) / 2;
  EXPECT_DOUBLE_EQ(g[0][1][2][0].item<double>(), expected);
  // Factor 1 is the identity.
  auto [same, same_valid] = ops::pool_grid(grid, valid, 1);
  EXPECT_TRUE(torch::equal(same, grid));
}

TEST(PoolGrid, GradientSpreadsEvenlyOverValidBlocks) {
  auto grid = torch::rand({2, 5, 6, 2}, torch::kDouble).set_requires_grad(true);
  auto valid = torch::rand({2, 5, 6}) > 0.1;
  auto [g, v] = ops::pool_grid(grid, valid, 2);
  auto w = torch::randn_like(g);
  auto analytic = torch::autograd::grad({(g * w).sum()}, {grid})[0];
  // Independent: the same pooling written with avg_pool2d (ceil mode, no padding counted).
  auto x = grid.detach().clone().set_requires_grad(true);
  auto pooled = torch::avg_pool2d(x.permute({0, 3, 1, 2}), 2, 2, 0, /*ceil_mode*/ true,
                                  /*count_include_pad*/ false)
                    .permute({0, 2, 3, 1});
  auto mask = v.unsqueeze(-1).to(torch::kDouble);
  auto expected = torch::autograd::grad({(pooled * mask * w).sum()}, {x})[0];
  EXPECT_TRUE(torch::allclose(analytic, expected, 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(g.masked_select(v.unsqueeze(-1).expand_as(g)),
                              pooled.masked_select(v.unsqueeze(-1).expand_as(g)), 1e-12, 1e-12));
}

// pool_grid is linear: its gradient is linear in the coarse gradient, and create_graph
// records it (border blocks of sizes not divisible by the factor included).
TEST(PoolGrid, DoubleBackwardMatchesFiniteDifferencesFloat64) {
  const auto grid = torch::rand({2, 5, 7, 2}, torch::kDouble) * 2 - 1;
  const auto valid = torch::rand({2, 5, 7}) > 0.1;
  for (const int64_t factor : {1, 3}) {
    SCOPED_TRACE("factor " + std::to_string(factor));
    const OpOfInputs op = [&](const std::vector<torch::Tensor>& x) {
      return std::get<0>(ops::pool_grid(x[0], valid, factor));
    };
    expect_create_graph_gives_the_same_gradients(op, {grid}, torch::randn_like(op({grid})));
    expect_gradgrad_matches_finite_differences(op, {grid}, 40 + factor);
  }
}

}  // namespace
}  // namespace mvcnet::test
