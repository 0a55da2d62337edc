#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model_fixtures.h"
#include "mvcnet/model/fusenet.h"

namespace mvcnet::test {
namespace {

using model::FuseNet;

int64_t ceil_div(int64_t a, int64_t b) { return (a + b - 1) / b; }

TEST(FuseNet, OutputSizesAtEveryScaleFor240x320AndAnOddSize) {
  torch::NoGradGuard no_grad;
  auto options = tiny_options(13);
  FuseNet net(options);
  net->eval();
  for (auto [H, W] : {std::pair<int64_t, int64_t>{240, 320}, {75, 101}}) {
    auto out = net->forward(torch::rand({2, 3, H, W}), smooth_depth(2, H, W));
    ASSERT_EQ(out.scores.size(), 5u);
    for (int64_t s = 0; s < 5; ++s) {
      const int64_t f = model::scale_factor(s);
      EXPECT_EQ(out.scores[s].sizes(), torch::IntArrayRef({2, 13, ceil_div(H, f), ceil_div(W, f)}))
          << H << "x" << W << " scale " << s;
      const int64_t channels = options.channels(model::kDecoderChannels[s].back());
      EXPECT_EQ(out.features[s].sizes(),
                torch::IntArrayRef({2, channels, ceil_div(H, f), ceil_div(W, f)}));
    }
  }
  EXPECT_EQ(ceil_div(240, 16), 15);  // the paper's coarsest scale, 20x15
}

TEST(FuseNet, ParameterCountOfTheFullWidthSF3ModelMatchesTheLayerTable) {
  model::FuseNetOptions o;  // 13 classes, width 1, SF3
  FuseNet net(o);
  int64_t counted = 0;
  for (const auto& p : net->parameters()) counted += p.numel();
  // Independent count: conv 3x3 (9*in*out weights + out biases) + BatchNorm (2*out).
  auto conv_bn = [](int64_t in, int64_t out) { return 9 * in * out + out + 2 * out; };
  int64_t expected = 0;
  const std::vector<std::vector<std::pair<int64_t, int64_t>>> rgb = {
      {{3, 64}, {64, 64}},
      {{64, 128}, {128, 128}},
      {{128, 256}, {256, 256}, {256, 256}},
      {{256, 512}, {512, 512}, {512, 512}},
      {{512, 512}, {512, 512}, {512, 512}}};
  for (const auto& block : rgb)
    for (auto [i, out] : block) expected += conv_bn(i, out);
  auto depth = rgb;
  depth[0][0].first = 1;
  for (int b = 0; b < 3; ++b)
    for (auto [i, out] : depth[b]) expected += conv_bn(i, out);
  const std::vector<std::pair<int64_t, int64_t>> decoder = {
      {512, 512}, {512, 512}, {512, 512}, {512, 512}, {512, 512}, {512, 256},
      {256, 256}, {256, 256}, {256, 128}, {128, 128}, {128, 64},  {64, 64}};
  for (auto [i, out] : decoder) expected += conv_bn(i, out);
  for (int64_t in : {512, 256, 128, 64, 64}) expected += in * 13 + 13;  // 1x1 heads
  std::printf("FuseNet-SF3, 13 classes, full width: %ld parameters\n", counted);
  EXPECT_EQ(counted, expected);
}

TEST(FuseNet, DepthNormalisationKeepsHolesAtZero) {
  auto depth = torch::tensor({0.0f, 2.0f, 5.0f, NAN, 20.0f}).view({1, 1, 1, 5});
  auto o = tiny_options();
  FuseNet scale(o);
  auto a = scale->normalize_depth(depth);
  EXPECT_TRUE(torch::allclose(a, torch::tensor({0.0f, 0.2f, 0.5f, 0.0f, 1.0f}).view({1, 1, 1, 5})));
  o.depth_normalization = model::DepthNormalization::kMinMax;
  FuseNet minmax(o);
  auto b = minmax->normalize_depth(depth);
  EXPECT_TRUE(torch::allclose(
      b, torch::tensor({0.0f, 0.0f, 1.0f / 6, 0.0f, 1.0f}).view({1, 1, 1, 5}), 1e-5, 1e-6));
}

TEST(FuseNet, BadOptionsAndInputsAreRefusedWithTheirName) {
  auto o = tiny_options();
  o.fused_blocks = 6;
  EXPECT_THROW(
      {
        try {
          FuseNet net(o);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("fused_blocks"), std::string::npos);
          throw;
        }
      },
      std::invalid_argument);
  FuseNet net(tiny_options());
  EXPECT_THROW(net->forward(torch::rand({1, 4, 8, 8}), torch::rand({1, 1, 8, 8})), c10::Error);
  EXPECT_THROW(net->forward(torch::rand({1, 3, 8, 8}), torch::rand({1, 1, 8, 9})), c10::Error);
}

TEST(FuseNet, FusedBlocksFromOneToFiveAllRun) {
  torch::NoGradGuard no_grad;
  for (int64_t F = 1; F <= 5; ++F) {
    auto o = tiny_options();
    o.fused_blocks = F;
    FuseNet net(o);
    EXPECT_EQ(static_cast<int64_t>(net->depth_encoder().size()), F);
    auto out = net->forward(torch::rand({1, 3, 33, 47}), smooth_depth(1, 33, 47));
    EXPECT_TRUE(torch::isfinite(out.scores.back()).all().item<bool>());
  }
}

}  // namespace
}  // namespace mvcnet::test
