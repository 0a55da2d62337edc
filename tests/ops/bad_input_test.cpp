// Every malformed argument gets a c10::Error that names the op, the argument and what
// was expected.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mvcnet_ops/ops.h"
#include "test_scenes.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;
using ::testing::AllOf;
using ::testing::HasSubstr;

#define EXPECT_OP_ERROR(stmt, ...)                                            \
  try {                                                                       \
    stmt;                                                                     \
    ADD_FAILURE() << "no error from: " #stmt;                                 \
  } catch (const c10::Error& e) {                                             \
    EXPECT_THAT(std::string(e.what_without_backtrace()), AllOf(__VA_ARGS__)); \
  }

struct WarpArgs {
  torch::Tensor depth = torch::ones({2, 1, 4, 5});
  torch::Tensor T = torch::eye(4).expand({2, 4, 4}).contiguous();
  torch::Tensor K = intrinsics(2, 5, 5, 2, 1.5);
};

TEST(BadInput, DepthWarpGrid) {
  WarpArgs a;
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth[0], a.T, a.K, a.K, 4, 5), HasSubstr("depth_key"),
                  HasSubstr("4-D"), HasSubstr("[B,1,H,W]"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth.repeat({1, 3, 1, 1}), a.T, a.K, a.K, 4, 5),
                  HasSubstr("'depth_key'"), HasSubstr("size 1 in dimension 1"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth.to(torch::kInt), a.T, a.K, a.K, 4, 5),
                  HasSubstr("'depth_key'"), HasSubstr("float32 or float64"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T.slice(0, 0, 1), a.K, a.K, 4, 5),
                  HasSubstr("'T_src_key'"), HasSubstr("batch size"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T.slice(2, 0, 3), a.K, a.K, 4, 5),
                  HasSubstr("'T_src_key'"), HasSubstr("[B,4,4]"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T, a.K.slice(1, 0, 2), a.K, 4, 5),
                  HasSubstr("'K_key'"), HasSubstr("[B,3,3]"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T, a.K, a.K.to(torch::kLong), 4, 5),
                  HasSubstr("'K_src'"), HasSubstr("dtype"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T, a.K, a.K, 0, 5), HasSubstr("'src_height'"),
                  HasSubstr("positive"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T, a.K, a.K, 4, 5, torch::ones({2, 1, 3, 5})),
                  HasSubstr("'depth_src'"), HasSubstr("src_height"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T, a.K, a.K, 4, 5, c10::nullopt, -0.1),
                  HasSubstr("'occlusion_tol'"));
  auto T_nan = a.T.clone();
  T_nan[1][0][3] = std::nan("");
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, T_nan, a.K, a.K, 4, 5), HasSubstr("'T_src_key'"),
                  HasSubstr("non-finite"), HasSubstr("batch 1"));
  auto T_bad_row = a.T.clone();
  T_bad_row[0][3][0] = 1;
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, T_bad_row, a.K, a.K, 4, 5),
                  HasSubstr("'T_src_key'"), HasSubstr("last row"));
  auto K_singular = a.K.clone();
  K_singular[0][0][0] = 0;
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T, K_singular, a.K, 4, 5), HasSubstr("'K_key'"),
                  HasSubstr("singular"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth.to_sparse(), a.T, a.K, a.K, 4, 5),
                  HasSubstr("'depth_key'"), HasSubstr("dense (strided)"), HasSubstr("Sparse"));
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T.to(torch::kMeta), a.K, a.K, 4, 5),
                  HasSubstr("'T_src_key'"), HasSubstr("same device"));
}

TEST(BadInput, WarpBilinear) {
  auto src = torch::rand({2, 3, 4, 5});
  auto grid = torch::zeros({2, 6, 7, 2});
  auto valid = torch::ones({2, 6, 7}, torch::kBool);
  EXPECT_OP_ERROR(ops::warp_bilinear(src[0], grid, valid), HasSubstr("'src'"),
                  HasSubstr("[B,C,Hs,Ws]"));
  EXPECT_OP_ERROR(ops::warp_bilinear(src, grid.slice(0, 0, 1), valid), HasSubstr("'grid'"),
                  HasSubstr("batch size of src"));
  EXPECT_OP_ERROR(ops::warp_bilinear(src, grid.repeat({1, 1, 1, 2}), valid), HasSubstr("'grid'"),
                  HasSubstr("[B,H,W,2]"));
  EXPECT_OP_ERROR(ops::warp_bilinear(src, grid.to(torch::kDouble), valid), HasSubstr("'grid'"),
                  HasSubstr("dtype of src"));
  EXPECT_OP_ERROR(ops::warp_bilinear(src, grid, valid.to(torch::kFloat)), HasSubstr("'valid'"),
                  HasSubstr("Bool"));
  EXPECT_OP_ERROR(ops::warp_bilinear(src, grid, valid.slice(2, 0, 6)), HasSubstr("'valid'"),
                  HasSubstr("leading sizes of grid"));
  EXPECT_OP_ERROR(ops::warp_bilinear(src.to_sparse(), grid, valid), HasSubstr("'src'"),
                  HasSubstr("dense (strided)"));
  EXPECT_OP_ERROR(ops::warp_bilinear(src, grid, valid.to(torch::kMeta)), HasSubstr("'valid'"),
                  HasSubstr("same device"));
}

TEST(BadInput, PoolGridViewMaxPoolAndLabelPool) {
  auto grid = torch::zeros({1, 4, 4, 2});
  auto valid = torch::ones({1, 4, 4}, torch::kBool);
  EXPECT_OP_ERROR(ops::pool_grid(grid, valid, 0), HasSubstr("'factor'"), HasSubstr("positive"));
  EXPECT_OP_ERROR(ops::pool_grid(grid.select(3, 0), valid, 2), HasSubstr("'grid'"),
                  HasSubstr("[B,H,W,2]"));
  EXPECT_OP_ERROR(ops::pool_grid(grid, valid.to(torch::kInt), 2), HasSubstr("'valid'"),
                  HasSubstr("Bool"));

  auto feats = torch::rand({3, 2, 4, 5, 6});
  auto fv = torch::ones({3, 2, 5, 6}, torch::kBool);
  EXPECT_OP_ERROR(ops::view_max_pool(feats[0], fv), HasSubstr("'feats'"), HasSubstr("[V,B,C,H,W]"));
  EXPECT_OP_ERROR(ops::view_max_pool(feats, fv.slice(0, 0, 2)), HasSubstr("'valid'"),
                  HasSubstr("number of views"));
  EXPECT_OP_ERROR(ops::view_max_pool(feats, fv.slice(3, 0, 5)), HasSubstr("'valid'"),
                  HasSubstr("width of feats"));
  EXPECT_OP_ERROR(ops::view_max_pool(feats.to(torch::kHalf), fv), HasSubstr("'feats'"),
                  HasSubstr("float32 or float64"));

  auto labels = torch::zeros({1, 4, 4}, torch::kLong);
  EXPECT_OP_ERROR(ops::stochastic_label_pool(labels.to(torch::kInt), 2), HasSubstr("'labels'"),
                  HasSubstr("Long"));
  EXPECT_OP_ERROR(ops::stochastic_label_pool(labels[0], 2), HasSubstr("'labels'"),
                  HasSubstr("[B,H,W]"));
  EXPECT_OP_ERROR(ops::stochastic_label_pool(labels, -1), HasSubstr("'factor'"));
  EXPECT_OP_ERROR(ops::stochastic_label_pool(labels, 2, 0, -5), HasSubstr("'seed'"));
}

// Devices are checked once per op, before the backend kernels; every op names the
// argument that is not a dense tensor, or on another device than the first tensor.
TEST(BadInput, DevicesOfEveryOp) {
  auto grid = torch::zeros({1, 4, 4, 2});
  auto valid = torch::ones({1, 4, 4}, torch::kBool);
  EXPECT_OP_ERROR(ops::pool_grid(grid.to_sparse(), valid, 2), HasSubstr("mvcnet::pool_grid"),
                  HasSubstr("'grid'"), HasSubstr("dense (strided)"));
  EXPECT_OP_ERROR(ops::pool_grid(grid, valid.to(torch::kMeta), 2), HasSubstr("'valid'"),
                  HasSubstr("same device"));

  auto feats = torch::rand({3, 2, 4, 5, 6});
  auto fv = torch::ones({3, 2, 5, 6}, torch::kBool);
  EXPECT_OP_ERROR(ops::view_max_pool(feats.to_sparse(), fv), HasSubstr("mvcnet::view_max_pool"),
                  HasSubstr("'feats'"), HasSubstr("dense (strided)"));
  EXPECT_OP_ERROR(ops::view_max_pool(feats, fv.to(torch::kMeta)), HasSubstr("'valid'"),
                  HasSubstr("same device"));

  auto labels = torch::zeros({1, 4, 4}, torch::kLong);
  EXPECT_OP_ERROR(ops::stochastic_label_pool(labels.to_sparse(), 2),
                  HasSubstr("mvcnet::stochastic_label_pool"), HasSubstr("'labels'"),
                  HasSubstr("dense (strided)"));

  WarpArgs a;
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth, a.T, a.K, a.K.to(torch::kMeta), 4, 5),
                  HasSubstr("'K_src'"), HasSubstr("same device"));
  EXPECT_OP_ERROR(
      ops::depth_warp_grid(a.depth, a.T, a.K, a.K, 4, 5, torch::ones({2, 1, 4, 5}, torch::kMeta)),
      HasSubstr("'depth_src'"), HasSubstr("same device"));
}

// Calls that skip autograd reach the backend kernels directly: those still check
// shapes, dtypes and scalar arguments themselves.
TEST(BadInput, BackendKernelsCheckArgumentsUnderInferenceMode) {
  c10::InferenceMode guard;
  WarpArgs a;
  EXPECT_OP_ERROR(ops::depth_warp_grid(a.depth[0], a.T, a.K, a.K, 4, 5), HasSubstr("'depth_key'"),
                  HasSubstr("4-D"));
  EXPECT_OP_ERROR(ops::warp_bilinear(torch::rand({2, 3, 4, 5}), torch::zeros({2, 6, 7, 2}),
                                     torch::ones({2, 6, 6}, torch::kBool)),
                  HasSubstr("'valid'"), HasSubstr("leading sizes of grid"));
  EXPECT_OP_ERROR(
      ops::pool_grid(torch::zeros({1, 4, 4, 2}), torch::ones({1, 4, 4}, torch::kBool), 0),
      HasSubstr("'factor'"), HasSubstr("positive"));
  EXPECT_OP_ERROR(
      ops::view_max_pool(torch::rand({3, 2, 4, 5, 6}), torch::ones({2, 2, 5, 6}, torch::kBool)),
      HasSubstr("'valid'"), HasSubstr("number of views"));
  EXPECT_OP_ERROR(ops::stochastic_label_pool(torch::zeros({1, 4, 4}, torch::kInt), 2),
                  HasSubstr("'labels'"), HasSubstr("Long"));
}

}  // namespace
}  // namespace mvcnet::test
