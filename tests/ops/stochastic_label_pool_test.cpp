#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <map>
#include <set>

#include "mvcnet_ops/ops.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;

TEST(StochasticLabelPool, FrequenciesMatchBlockFrequencies) {
  // Every 4x4 block holds 8 px of class 1, 4 of class 2, 3 of class 3 and 1 void pixel,
  // so each output must be 1, 2, 3 with probabilities 8/15, 4/15, 3/15.
  auto block =
      torch::tensor({1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 0}, torch::kLong).view({4, 4});
  auto labels = block.repeat({8, 8}).unsqueeze(0);  // 64 blocks
  std::map<int64_t, int64_t> count;
  int64_t total = 0;
  for (int64_t seed = 0; seed < 200; ++seed) {
    auto out = ops::stochastic_label_pool(labels, 4, 0, seed);
    ASSERT_EQ(out.sizes(), torch::IntArrayRef({1, 8, 8}));
    for (int64_t c = 0; c <= 3; ++c) count[c] += (out == c).sum().item<int64_t>();
    total += out.numel();
  }
  EXPECT_EQ(count[0], 0);
  const double p[] = {8.0 / 15, 4.0 / 15, 3.0 / 15};
  double chi2 = 0;
  for (int c = 1; c <= 3; ++c) {
    const double e = p[c - 1] * total;
    chi2 += (count[c] - e) * (count[c] - e) / e;
  }
  // 2 degrees of freedom: P(chi2 > 27.6) = 1e-6. Deterministic, as the seeds are fixed.
  EXPECT_LT(chi2, 27.6) << count[1] << " " << count[2] << " " << count[3];
  // And not a degenerate draw: every class does appear.
  EXPECT_GT(count[3], total / 10);
}

TEST(StochasticLabelPool, VoidOnlyForAllVoidBlocksAndLabelsComeFromTheBlock) {
  auto labels = torch::randint(1, 14, {2, 9, 11}, torch::kLong);
  labels.slice(1, 0, 3).slice(2, 0, 3).zero_();  // block (0,0) all void
  labels[0][4][4] = 0;
  auto out = ops::stochastic_label_pool(labels, 3, 0, 11);
  ASSERT_EQ(out.sizes(), torch::IntArrayRef({2, 3, 4}));  // ceil(9/3), ceil(11/3)
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t y = 0; y < 3; ++y)
      for (int64_t x = 0; x < 4; ++x) {
        auto blk = labels[b].slice(0, 3 * y, 3 * y + 3).slice(1, 3 * x, 3 * x + 3);
        const int64_t l = out[b][y][x].item<int64_t>();
        if ((blk == 0).all().item<bool>()) {
          EXPECT_EQ(l, 0);
        } else {
          EXPECT_NE(l, 0);
          EXPECT_TRUE((blk == l).any().item<bool>());
        }
      }
  // Another void label.
  auto l255 = torch::full({1, 2, 2}, 255, torch::kLong);
  l255[0][1][1] = 4;
  EXPECT_EQ(ops::stochastic_label_pool(l255, 2, 255, 0).item<int64_t>(), 4);
  EXPECT_TRUE(torch::equal(ops::stochastic_label_pool(labels, 1, 0, 5), labels));
}

TEST(StochasticLabelPool, SeededResultsAreReproducibleForAnyThreadCount) {
  auto labels = torch::randint(0, 5, {3, 40, 50}, torch::kLong);
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  auto a = ops::stochastic_label_pool(labels, 4, 0, 123);
  at::set_num_threads(2);
  auto b = ops::stochastic_label_pool(labels, 4, 0, 123);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_FALSE(torch::equal(a, ops::stochastic_label_pool(labels, 4, 0, 124)));
  // seed = -1 follows the global generator.
  torch::manual_seed(9);
  auto c = ops::stochastic_label_pool(labels, 4);
  torch::manual_seed(9);
  EXPECT_TRUE(torch::equal(c, ops::stochastic_label_pool(labels, 4)));
  EXPECT_EQ(ops::stochastic_label_pool(torch::zeros({0, 4, 4}, torch::kLong), 2).size(0), 0);
}

}  // namespace
}  // namespace mvcnet::test
