// The composite (stock ATen) implementation that every non-CPU device runs, against the
// CPU kernels: forward and every gradient on random scenes, special values, empty
// batches, non-contiguous inputs, and the meta device for shapes, dtypes and devices.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <limits>

#include "every_path.h"
#include "mvcnet_ops/composite_on_cpu.h"
#include "mvcnet_ops/ops.h"
#include "test_scenes.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;
using ::testing::HasSubstr;

// Runs fn once on the CPU kernels and once on the composite path, restoring the switch.
template <typename Fn>
auto kernel_and_composite(Fn&& fn) {
  const bool before = ops::composite_on_cpu();
  ops::set_composite_on_cpu(false);
  auto kernel = fn();
  ops::set_composite_on_cpu(true);
  auto composite = fn();
  ops::set_composite_on_cpu(before);
  return std::make_pair(kernel, composite);
}

// The tolerances: float32 to 1e-5, float64 to 1e-10 (relative and absolute).
double tolerance(const torch::Tensor& t) {
  return t.scalar_type() == torch::kDouble ? 1e-10 : 1e-5;
}

void expect_close(const torch::Tensor& kernel, const torch::Tensor& composite, const char* what) {
  ASSERT_EQ(kernel.sizes(), composite.sizes()) << what;
  ASSERT_EQ(kernel.scalar_type(), composite.scalar_type()) << what;
  if (kernel.is_floating_point()) {
    const double tol = tolerance(kernel);
    EXPECT_TRUE(torch::allclose(kernel, composite, tol, tol, /*equal_nan=*/true))
        << what << ": max difference "
        << (kernel - composite).abs().nan_to_num(0).max().item<double>();
  } else {
    EXPECT_TRUE(torch::equal(kernel, composite)) << what;
  }
}

struct Scene {
  torch::Tensor depth, T, K_key, K_src, depth_src;
  int64_t Hs, Ws;
};

Scene random_scene(int64_t B, int64_t H, int64_t W, int64_t Hs, int64_t Ws, torch::Dtype dtype,
                   torch::Generator& gen) {
  Scene s;
  s.depth = random_depth(B, H, W, gen, 0.05, dtype);
  std::vector<torch::Tensor> poses;
  for (int64_t b = 0; b < B; ++b) poses.push_back(random_pose(gen));
  s.T = torch::stack(poses).to(dtype);
  s.K_key = intrinsics(B, 0.9 * W, 0.9 * W, (W - 1) / 2.0, (H - 1) / 2.0, dtype);
  s.K_src = intrinsics(B, 0.8 * Ws, 0.8 * Ws, (Ws - 1) / 2.0, (Hs - 1) / 2.0, dtype);
  s.depth_src = random_depth(B, Hs, Ws, gen, 0.1, dtype);
  s.Hs = Hs, s.Ws = Ws;
  return s;
}

class Composite : public ::testing::TestWithParam<torch::Dtype> {};

TEST_P(Composite, DepthWarpGridOnRandomScenes) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  auto gen = at::detail::createCPUGenerator(11);
  for (int trial = 0; trial < 4; ++trial) {
    const auto s = random_scene(3, 17 + trial, 23, 19, 21 + 2 * trial, GetParam(), gen);
    for (bool occlusion : {false, true}) {
      auto [k, c] = kernel_and_composite([&] {
        return ops::depth_warp_grid(s.depth, s.T, s.K_key, s.K_src, s.Hs, s.Ws,
                                    occlusion ? s.depth_src : torch::Tensor(), 0.05);
      });
      expect_close(std::get<0>(k), std::get<0>(c), "grid");
      expect_close(std::get<1>(k), std::get<1>(c), "valid");
      EXPECT_GT(std::get<1>(k).sum().item<int64_t>(), 0);
    }
  }
}

torch::Tensor composite_random_grid(int64_t B, int64_t H, int64_t W, torch::Generator& gen,
                                    torch::Dtype dtype) {
  // Beyond [-1, 1], so that border taps and points outside are exercised.
  return (torch::rand({B, H, W, 2}, gen, torch::kDouble) * 2.4 - 1.2).to(dtype);
}

TEST_P(Composite, WarpBilinearAndItsGradientsOnRandomGrids) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  auto gen = at::detail::createCPUGenerator(12);
  for (auto [Hs, Ws] : {std::pair<int64_t, int64_t>{9, 13}, {1, 7}, {6, 1}}) {
    auto src = torch::randn({2, 5, Hs, Ws}, gen, torch::kDouble).to(GetParam());
    auto grid = composite_random_grid(2, 11, 8, gen, GetParam());
    auto valid = torch::rand({2, 11, 8}, gen, torch::kDouble) > 0.2;
    auto grad_out = torch::randn({2, 5, 11, 8}, gen, torch::kDouble).to(GetParam());
    auto [k, c] = kernel_and_composite([&] {
      auto s = src.clone().requires_grad_(true), g = grid.clone().requires_grad_(true);
      auto out = ops::warp_bilinear(s, g, valid);
      auto grads = torch::autograd::grad({out}, {s, g}, {grad_out});
      return std::vector<torch::Tensor>{out.detach(), grads[0], grads[1]};
    });
    expect_close(k[0], c[0], "warp_bilinear");
    expect_close(k[1], c[1], "d/d src");
    expect_close(k[2], c[2], "d/d grid");
  }
}

TEST_P(Composite, PoolGridAndItsGradient) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  auto gen = at::detail::createCPUGenerator(13);
  for (int64_t factor : {1, 2, 3, 5, 40}) {
    auto grid = composite_random_grid(2, 13, 17, gen, GetParam());
    auto valid = torch::rand({2, 13, 17}, gen, torch::kDouble) > 0.05;
    auto [k, c] = kernel_and_composite([&] {
      auto g = grid.clone().requires_grad_(true);
      auto [coarse, coarse_valid] = ops::pool_grid(g, valid, factor);
      auto grad = torch::autograd::grad({coarse}, {g}, {torch::ones_like(coarse) * 0.5})[0];
      return std::vector<torch::Tensor>{coarse.detach(), coarse_valid, grad};
    });
    expect_close(k[0], c[0], "coarse grid");
    expect_close(k[1], c[1], "coarse valid");
    expect_close(k[2], c[2], "d/d grid");
  }
}

TEST_P(Composite, ViewMaxPoolTiesNaNsInfinitiesAndGradient) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  auto gen = at::detail::createCPUGenerator(14);
  // Few distinct values, so that ties between views are common.
  auto feats = (torch::randint(0, 4, {4, 2, 3, 9, 10}, gen) - 1.0).to(GetParam());
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  feats.index_put_({1, 0, 0, 0, 0}, nan);  // two NaNs: the first valid one wins
  feats.index_put_({3, 0, 0, 0, 0}, nan);
  feats.index_put_({torch::indexing::Slice(), 1, 1, 2, 3}, -inf);  // all -inf
  auto valid = torch::rand({4, 2, 9, 10}, gen, torch::kDouble) > 0.3;
  valid.index_put_({torch::indexing::Slice(), 0, 0, 0}, true);
  valid.index_put_({0, 1, 2, 3}, false);  // an invalid view ties with the valid -inf ones
  valid.index_put_({torch::indexing::Slice(1, torch::indexing::None), 1, 2, 3}, true);
  valid.index_put_({torch::indexing::Slice(), 1, 4, 4}, false);  // no valid view
  auto grad = torch::randn({2, 3, 9, 10}, gen, torch::kDouble).to(GetParam());
  auto [k, c] = kernel_and_composite([&] {
    auto f = feats.clone().requires_grad_(true);
    auto [pooled, index] = ops::view_max_pool(f, valid);
    auto g = torch::autograd::grad({pooled}, {f}, {grad})[0];
    return std::vector<torch::Tensor>{pooled.detach(), index, g};
  });
  expect_close(k[0], c[0], "pooled");
  expect_close(k[1], c[1], "view_index");
  expect_close(k[2], c[2], "d/d feats");
  EXPECT_EQ(c[1].index({0, 0, 0, 0}).item<int64_t>(), 1);
  EXPECT_EQ(c[1].index({1, 1, 2, 3}).item<int64_t>(), 1);
  EXPECT_EQ(c[1].index({1, 0, 4, 4}).item<int64_t>(), -1);
}

INSTANTIATE_TEST_SUITE_P(Float32AndFloat64, Composite,
                         ::testing::Values(torch::kFloat, torch::kDouble));

TEST(CompositeOps, StochasticLabelPoolGivesTheKernelsLabelsForEverySeed) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  auto gen = at::detail::createCPUGenerator(15);
  auto labels = torch::randint(0, 6, {3, 29, 31}, gen);
  labels.slice(1, 0, 8).slice(2, 0, 8).zero_();  // all-void blocks
  for (int64_t factor : {1, 2, 4, 7, 64})
    for (int64_t seed : {0, 1, 12345}) {
      auto [k, c] = kernel_and_composite(
          [&] { return ops::stochastic_label_pool(labels, factor, /*void_label=*/0, seed); });
      expect_close(k, c, "labels");
    }
  // seed -1 draws from the default generator: the same draw after the same manual_seed.
  auto [k, c] = kernel_and_composite([&] {
    torch::manual_seed(3);
    return ops::stochastic_label_pool(labels, 4, 0, -1);
  });
  expect_close(k, c, "labels, seed -1");
}

TEST(CompositeOps, EmptyBatchesAndNonContiguousInputs) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  auto gen = at::detail::createCPUGenerator(16);
  const auto s = random_scene(2, 12, 14, 12, 14, torch::kFloat, gen);
  // Non-contiguous views of the same values: transposed copies, strided slices.
  auto depth_nc = s.depth.transpose(2, 3).contiguous().transpose(2, 3);
  auto src = torch::randn({2, 14, 3, 12}, gen).permute({0, 2, 3, 1});  // [2,3,12,14]
  auto [k, c] = kernel_and_composite([&] {
    auto [grid, valid] = ops::depth_warp_grid(depth_nc, s.T, s.K_key, s.K_src, 12, 14);
    auto out = ops::warp_bilinear(src, grid.transpose(1, 2).contiguous().transpose(1, 2), valid);
    auto [coarse, cv] = ops::pool_grid(grid.transpose(1, 2).contiguous().transpose(1, 2), valid, 3);
    auto feats = torch::stack({out, out.flip(3)}).transpose(3, 4).contiguous().transpose(3, 4);
    auto [pooled, index] = ops::view_max_pool(feats, torch::stack({valid, valid}));
    return std::vector<torch::Tensor>{grid, valid, out, coarse, cv, pooled, index};
  });
  for (size_t i = 0; i < k.size(); ++i) expect_close(k[i], c[i], "non-contiguous");

  auto [ke, ce] = kernel_and_composite([&] {
    auto [grid, valid] =
        ops::depth_warp_grid(torch::ones({0, 1, 5, 6}), torch::zeros({0, 4, 4}),
                             torch::zeros({0, 3, 3}), torch::zeros({0, 3, 3}), 5, 6);
    auto out = ops::warp_bilinear(torch::rand({0, 3, 5, 6}), grid, valid);
    auto [coarse, cv] = ops::pool_grid(grid, valid, 2);
    auto [pooled, index] =
        ops::view_max_pool(torch::rand({2, 0, 3, 5, 6}), torch::ones({2, 0, 5, 6}, torch::kBool));
    auto none =
        ops::view_max_pool(torch::rand({0, 1, 3, 5, 6}), torch::ones({0, 1, 5, 6}, torch::kBool));
    auto labels = ops::stochastic_label_pool(torch::zeros({0, 5, 6}, torch::kLong), 2, 0, 1);
    return std::vector<torch::Tensor>{
        grid, valid, out, coarse, cv, pooled, index, std::get<0>(none), std::get<1>(none), labels};
  });
  for (size_t i = 0; i < ke.size(); ++i) {
    EXPECT_EQ(ke[i].sizes(), ce[i].sizes()) << i;
    EXPECT_EQ(ke[i].scalar_type(), ce[i].scalar_type()) << i;
  }
  EXPECT_TRUE(torch::equal(ke[7], ce[7]));  // no views: pooled 0, index -1
  EXPECT_TRUE(torch::equal(ke[8], ce[8]));
}

// Meta tensors run the composite path without data: every op and backward op gives the
// CPU kernels' output shapes and dtypes, on the meta device.
TEST(CompositeOps, EveryOpOnTheMetaDevice) {
  auto gen = at::detail::createCPUGenerator(17);
  const auto s = random_scene(2, 10, 12, 9, 11, torch::kDouble, gen);
  const auto meta = [](const torch::Tensor& t) { return t.to(torch::kMeta); };
  const auto same = [](const torch::Tensor& cpu, const torch::Tensor& m, const char* what) {
    EXPECT_EQ(m.device().type(), torch::kMeta) << what;
    EXPECT_EQ(cpu.sizes(), m.sizes()) << what;
    EXPECT_EQ(cpu.scalar_type(), m.scalar_type()) << what;
  };
  auto [grid, valid] = ops::depth_warp_grid(s.depth, s.T, s.K_key, s.K_src, 9, 11, s.depth_src);
  auto [mgrid, mvalid] = ops::depth_warp_grid(meta(s.depth), meta(s.T), meta(s.K_key),
                                              meta(s.K_src), 9, 11, meta(s.depth_src));
  same(grid, mgrid, "depth_warp_grid grid");
  same(valid, mvalid, "depth_warp_grid valid");

  auto src = torch::rand({2, 4, 9, 11}, torch::kDouble);
  auto out = ops::warp_bilinear(src, grid, valid);
  auto msrc = meta(src).requires_grad_(true), mg = mgrid.clone().requires_grad_(true);
  auto mout = ops::warp_bilinear(msrc, mg, mvalid);
  same(out, mout, "warp_bilinear");
  auto mgrads = torch::autograd::grad({mout}, {msrc, mg}, {torch::ones_like(mout)});
  same(src, mgrads[0], "d warp_bilinear / d src");
  same(grid, mgrads[1], "d warp_bilinear / d grid");

  auto [coarse, cvalid] = ops::pool_grid(grid, valid, 3);
  auto mgp = mgrid.clone().requires_grad_(true);
  auto [mcoarse, mcvalid] = ops::pool_grid(mgp, mvalid, 3);
  same(coarse, mcoarse, "pool_grid grid");
  same(cvalid, mcvalid, "pool_grid valid");
  same(grid, torch::autograd::grad({mcoarse}, {mgp}, {torch::ones_like(mcoarse)})[0],
       "d pool_grid / d grid");

  auto feats = torch::rand({3, 2, 4, 10, 12}, torch::kDouble);
  auto fvalid = torch::ones({3, 2, 10, 12}, torch::kBool);
  auto [pooled, index] = ops::view_max_pool(feats, fvalid);
  auto mf = meta(feats).requires_grad_(true);
  auto [mpooled, mindex] = ops::view_max_pool(mf, meta(fvalid));
  same(pooled, mpooled, "view_max_pool pooled");
  same(index, mindex, "view_max_pool view_index");
  same(feats, torch::autograd::grad({mpooled}, {mf}, {torch::ones_like(mpooled)})[0],
       "d view_max_pool / d feats");

  auto labels = torch::randint(0, 5, {2, 10, 12}, gen);
  same(ops::stochastic_label_pool(labels, 4, 0, 2),
       ops::stochastic_label_pool(meta(labels), 4, 0, 2), "stochastic_label_pool");
}

// A call that mixes devices reaches the composite path (the dispatcher prefers the
// non-CPU device), which names the argument even when InferenceMode skips autograd.
TEST(CompositeOps, MixedDevicesAreNamedUnderInferenceMode) {
  c10::InferenceMode guard;
  auto src = torch::rand({1, 2, 4, 5});
  auto grid = torch::zeros({1, 3, 3, 2});
  auto valid = torch::ones({1, 3, 3}, torch::kBool);
  try {
    ops::warp_bilinear(src, grid, valid.to(torch::kMeta));
    ADD_FAILURE() << "no error";
  } catch (const c10::Error& e) {
    EXPECT_THAT(e.what_without_backtrace(), HasSubstr("'valid'"));
    EXPECT_THAT(e.what_without_backtrace(), HasSubstr("same device"));
  }
  try {
    ops::view_max_pool(torch::rand({2, 1, 1, 3, 3}).to(torch::kMeta),
                       torch::ones({2, 1, 3, 3}, torch::kBool));
    ADD_FAILURE() << "no error";
  } catch (const c10::Error& e) {
    EXPECT_THAT(e.what_without_backtrace(), HasSubstr("mvcnet::view_max_pool"));
    EXPECT_THAT(e.what_without_backtrace(), HasSubstr("'valid'"));
  }
}

TEST(CompositeOps, TheSwitchStartsFromTheEnvironment) {
  const char* env = std::getenv("MVCNET_OPS_COMPOSITE");
  EXPECT_EQ(ops::composite_on_cpu(), env != nullptr && std::string(env) == "1");
}

}  // namespace
}  // namespace mvcnet::test
