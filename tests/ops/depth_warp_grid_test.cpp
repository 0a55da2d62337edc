#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../reference/aten_reference.h"
#include "mvcnet_ops/ops.h"
#include "test_scenes.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;

TEST(DepthWarpGrid, IdentityPoseGivesPixelCentres) {
  const int64_t H = 12, W = 16;
  auto depth = torch::full({1, 1, H, W}, 2.0);
  auto K = intrinsics(1, 20, 21, 7.5, 5.5);
  auto T = torch::eye(4).unsqueeze(0);
  auto [grid, valid] = ops::depth_warp_grid(depth, T, K, K, H, W);
  ASSERT_TRUE(valid.all().item<bool>());
  auto xs = torch::linspace(-1, 1, W).view({1, W}).expand({H, W});
  auto ys = torch::linspace(-1, 1, H).view({H, 1}).expand({H, W});
  EXPECT_TRUE(torch::allclose(grid[0].select(2, 0), xs, 1e-6, 1e-6));
  EXPECT_TRUE(torch::allclose(grid[0].select(2, 1), ys, 1e-6, 1e-6));
}

TEST(DepthWarpGrid, FrontoParallelTranslationShiftsByFxTOverZ) {
  const int64_t H = 20, W = 30;
  const double fx = 25, Z = 2.5, t = 0.4;  // shift = fx * t / Z = 4 px
  auto depth = torch::full({1, 1, H, W}, Z, torch::kDouble);
  auto K = intrinsics(1, fx, 24, 14.5, 9.5, torch::kDouble);
  auto T = rigid(0, 0, 1, 0, t, 0, 0).unsqueeze(0);
  auto [grid, valid] = ops::depth_warp_grid(depth, T, K, K, H, W);
  const double shift = fx * t / Z;
  for (int64_t v = 0; v < H; ++v)
    for (int64_t u = 0; u < W; ++u) {
      const double us = u + shift;
      const bool inside = us <= W - 1;
      ASSERT_EQ(valid[0][v][u].item<bool>(), inside) << "pixel " << u << "," << v;
      if (inside)
        EXPECT_NEAR(grid[0][v][u][0].item<double>(), us * 2 / (W - 1) - 1, 1e-12);
      else
        EXPECT_EQ(grid[0][v][u][0].item<double>(), -2.0);
    }
}

TEST(DepthWarpGrid, MissingDepthAndPointsBehindTheCameraAreInvalid) {
  auto depth = torch::full({1, 1, 2, 3}, 1.0);
  depth[0][0][0][0] = 0.0;
  depth[0][0][0][1] = std::nan("");
  depth[0][0][0][2] = -1.0;
  auto K = intrinsics(1, 2, 2, 1, 0.5);
  auto [grid, valid] = ops::depth_warp_grid(depth, torch::eye(4).unsqueeze(0), K, K, 2, 3);
  EXPECT_FALSE(valid[0][0].any().item<bool>());
  EXPECT_TRUE(valid[0][1].all().item<bool>());
  // Moving the source camera 2 m forward puts every point (Z = 1) behind it.
  auto [g2, v2] = ops::depth_warp_grid(depth, rigid(0, 0, 1, 0, 0, 0, -2).unsqueeze(0), K, K, 2, 3);
  EXPECT_FALSE(v2.any().item<bool>());
}

TEST(DepthWarpGrid, AgreesWithAtenCompositionOnRandomScenes) {
  auto gen = at::detail::createCPUGenerator(7);
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    const int64_t B = 3, H = 24, W = 32, Hs = 20, Ws = 28;
    auto depth = random_depth(B, H, W, gen, 0.05, dtype);
    auto depth_src = random_depth(B, Hs, Ws, gen, 0.05, dtype);
    auto T = torch::stack({random_pose(gen), random_pose(gen), random_pose(gen)});
    auto Kk = intrinsics(B, 30, 31, 15.5, 11.5, dtype);
    auto Ks = intrinsics(B, 26, 27, 13.2, 9.7, dtype);
    for (bool occl : {false, true}) {
      auto ds = occl ? depth_src : torch::Tensor();
      auto [grid, valid] = ops::depth_warp_grid(
          depth, T, Kk, Ks, Hs, Ws, occl ? c10::optional<at::Tensor>(ds) : c10::nullopt);
      auto [rgrid, rvalid] = reference::depth_warp_grid(depth, T, Kk, Ks, Hs, Ws, ds);
      // Pixels within float rounding of the image border may flip; there must be few.
      const auto mismatch = (valid != rvalid).sum().item<int64_t>();
      EXPECT_LE(mismatch, 2) << "dtype " << dtype << " occlusion " << occl;
      auto both = (valid & rvalid).unsqueeze(-1).expand_as(grid);
      // Without the occlusion test most pixels are seen; the unrelated random source
      // depth then rejects most of them, but not all.
      EXPECT_GT(both.sum().item<int64_t>() / 2, occl ? B * H * W / 20 : B * H * W / 2);
      auto diff = (grid - rgrid).masked_select(both).abs().max().item<double>();
      EXPECT_LT(diff, 1e-5) << "dtype " << dtype;
    }
  }
}

TEST(DepthWarpGrid, NearObjectInSourceOccludesFarKeyframePoint) {
  const int64_t H = 10, W = 10;
  auto K = intrinsics(1, 10, 10, 4.5, 4.5);
  auto T = torch::eye(4).unsqueeze(0);
  auto depth_key = torch::full({1, 1, H, W}, 3.0);
  auto depth_src = torch::full({1, 1, H, W}, 3.0);
  // A box at 1 m in front of the source camera covering the centre.
  depth_src.slice(2, 3, 7).slice(3, 3, 7).fill_(1.0);
  auto [g0, without] = ops::depth_warp_grid(depth_key, T, K, K, H, W);
  auto [g1, with] = ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
  EXPECT_TRUE(without.all().item<bool>());
  EXPECT_FALSE(with[0].slice(0, 4, 6).slice(1, 4, 6).any().item<bool>());
  EXPECT_TRUE(with[0][0].all().item<bool>());
  EXPECT_TRUE(with[0][9].all().item<bool>());
  // Missing source depth proves nothing: those points stay valid.
  depth_src.zero_();
  auto [g2, unknown] = ops::depth_warp_grid(depth_key, T, K, K, H, W, depth_src, 0.05);
  EXPECT_TRUE(unknown.all().item<bool>());
}

TEST(DepthWarpGrid, EmptyBatchAndNonContiguousInputs) {
  auto K = intrinsics(0, 10, 10, 4.5, 4.5);
  auto [g, v] =
      ops::depth_warp_grid(torch::zeros({0, 1, 5, 6}), torch::zeros({0, 4, 4}), K, K, 5, 6);
  EXPECT_EQ(g.sizes(), torch::IntArrayRef({0, 5, 6, 2}));
  EXPECT_EQ(v.sizes(), torch::IntArrayRef({0, 5, 6}));

  auto gen = at::detail::createCPUGenerator(3);
  auto depth = random_depth(2, 8, 12, gen).transpose(2, 3).contiguous().transpose(2, 3);
  ASSERT_FALSE(depth.is_contiguous());
  auto T = torch::stack({random_pose(gen), random_pose(gen)})
               .transpose(1, 2)
               .contiguous()
               .transpose(1, 2);
  auto K2 = intrinsics(2, 10, 10, 5.5, 3.5);
  auto [a, av] = ops::depth_warp_grid(depth, T, K2, K2, 8, 12);
  auto [b, bv] = ops::depth_warp_grid(depth.contiguous(), T.contiguous(), K2, K2, 8, 12);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_TRUE(torch::equal(av, bv));
}

}  // namespace
}  // namespace mvcnet::test
