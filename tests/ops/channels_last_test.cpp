// Channels-last (NHWC) inputs of warp_bilinear and view_max_pool against the same values
// in NCHW, forward and backward, on every path. The AVX2 kernels work on NHWC memory
// directly (issue 15): the same arithmetic in the same order, so bit-identical results;
// outputs and gradients come back in the input's memory format.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "every_path.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::test {
namespace {

constexpr auto kNhwc = torch::MemoryFormat::ChannelsLast;

bool nhwc(const torch::Tensor& t) { return !t.is_contiguous() && t.is_contiguous(kNhwc); }

// Exact on the kernels; the composite path's ATen ops may reorder sums by layout.
void expect_same(const torch::Tensor& got, const torch::Tensor& want, OpsPath path,
                 const char* what) {
  if (path == OpsPath::composite)
    EXPECT_TRUE(torch::allclose(got, want, 1e-5, 1e-6)) << what << (got - want).abs().max();
  else
    EXPECT_TRUE(torch::equal(got, want)) << what << " differs by " << (got - want).abs().max();
}

TEST(ChannelsLast, WarpBilinearEqualsNchwForwardAndBackward) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  on_every_path([](OpsPath path) {
    // 20 channels: one full block of 16 and a partial one (masked loads and stores).
    for (const int64_t C : {3, 16, 20}) {
      SCOPED_TRACE("C = " + std::to_string(C));
      torch::manual_seed(C);
      const auto src = torch::randn({2, C, 9, 13});
      const auto grid = torch::rand({2, 7, 11, 2}) * 2.4 - 1.2;  // some taps outside
      const auto valid = torch::rand({2, 7, 11}) > 0.2;
      const auto g = torch::randn({2, C, 7, 11});
      auto run = [&](torch::MemoryFormat format) {
        auto s = src.clone(format).requires_grad_(true);
        auto gr = grid.clone().requires_grad_(true);
        auto out = ops::warp_bilinear(s, gr, valid);
        (out * g).sum().backward();
        return std::make_tuple(out, s.grad(), gr.grad());
      };
      const auto [out_n, gsrc_n, ggrid_n] = run(torch::MemoryFormat::Contiguous);
      const auto [out_c, gsrc_c, ggrid_c] = run(kNhwc);
      expect_same(out_c, out_n, path, "output");
      expect_same(gsrc_c, gsrc_n, path, "grad src");
      expect_same(ggrid_c, ggrid_n, path, "grad grid");
      if (path != OpsPath::composite) {
        EXPECT_TRUE(nhwc(out_c)) << "output strides " << out_c.strides();
        EXPECT_TRUE(nhwc(gsrc_c)) << "grad strides " << gsrc_c.strides();
        EXPECT_TRUE(out_n.is_contiguous());
      }
    }
  });
}

// [V,B,C,H,W] with every view channels-last, as the MaxPool variant builds it.
torch::Tensor views_nhwc(const torch::Tensor& feats) {
  const auto& z = feats.sizes();
  auto t = torch::empty({z[0], z[1], z[3], z[4], z[2]}).permute({0, 1, 4, 2, 3});
  return t.copy_(feats);
}

TEST(ChannelsLast, ViewMaxPoolEqualsNchwForwardAndBackward) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  on_every_path([](OpsPath path) {
    for (const int64_t C : {2, 20, 64}) {
      SCOPED_TRACE("C = " + std::to_string(C));
      torch::manual_seed(C);
      const int64_t V = 3, B = 2, H = 6, W = 7;
      // Ties (rounded values), a NaN, and pixels no view sees.
      auto feats = (torch::randn({V, B, C, H, W}) * 2).round();
      feats[1][0][0][2][3] = std::numeric_limits<float>::quiet_NaN();
      auto valid = torch::rand({V, B, H, W}) > 0.3;
      valid.select(3, 0).select(2, 0).fill_(false);
      const auto g = torch::randn({B, C, H, W});
      auto run = [&](bool channels_last) {
        auto f = (channels_last ? views_nhwc(feats) : feats.clone()).requires_grad_(true);
        auto [pooled, index] = ops::view_max_pool(f, valid);
        (pooled.nan_to_num(0) * g).sum().backward();
        return std::make_tuple(pooled, index, f.grad());
      };
      const auto [pooled_n, index_n, grad_n] = run(false);
      const auto [pooled_c, index_c, grad_c] = run(true);
      EXPECT_TRUE(torch::equal(index_c, index_n));
      EXPECT_TRUE(torch::equal(pooled_c.nan_to_num(1e9), pooled_n.nan_to_num(1e9)));
      expect_same(grad_c, grad_n, path, "grad feats");
      if (path != OpsPath::composite) {
        EXPECT_TRUE(nhwc(pooled_c)) << "pooled strides " << pooled_c.strides();
        EXPECT_TRUE(nhwc(grad_c[0])) << "grad strides " << grad_c.strides();
      }
    }
  });
}

}  // namespace
}  // namespace mvcnet::test
