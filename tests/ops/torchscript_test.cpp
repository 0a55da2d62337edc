// TorchScript code that calls every op through the dispatcher (mvcnet.<op> in the
// source) is compiled, saved, loaded and run, and agrees with the C++ entry points.
#include <gtest/gtest.h>
#include <torch/csrc/jit/frontend/resolver.h>
#include <torch/csrc/jit/frontend/sugared_value.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <filesystem>

#include "mvcnet_ops/ops.h"
#include "test_scenes.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;

// Lets TorchScript source say mvcnet.op(...) for torch.ops.mvcnet.op(...).
struct OpsResolver : torch::jit::Resolver {
  std::shared_ptr<torch::jit::SugaredValue> resolveValue(
      const std::string& name, torch::jit::GraphFunction& m,
      const torch::jit::SourceRange& loc) override {
    if (name == "mvcnet") return std::make_shared<torch::jit::BuiltinModule>("mvcnet");
    return torch::jit::nativeResolver()->resolveValue(name, m, loc);
  }
};

constexpr const char* kSource = R"JIT(
def forward(self, depth_key, T, K, src, depth_src, labels, feats, fvalid):
    grid, valid = mvcnet.depth_warp_grid(depth_key, T, K, K, src.size(2), src.size(3), depth_src, 0.05)
    warped = mvcnet.warp_bilinear(src, grid, valid)
    g2, v2 = mvcnet.pool_grid(grid, valid, 2)
    pooled, index = mvcnet.view_max_pool(feats, fvalid)
    coarse = mvcnet.stochastic_label_pool(labels, 2, 0, 7)
    return warped, g2, v2, pooled, index, coarse
)JIT";

TEST(TorchScript, ScriptedOpsSaveLoadRunAndBackpropagate) {
  torch::jit::Module m("OpsModule");
  m.define(kSource, std::make_shared<OpsResolver>());
  const auto path = std::filesystem::temp_directory_path() / "mvcnet_ops_torchscript_test.pt";
  m.save(path.string());
  auto loaded = torch::jit::load(path.string());
  std::filesystem::remove(path);

  auto gen = at::detail::createCPUGenerator(5);
  auto depth = random_depth(2, 8, 10, gen);
  auto T = torch::stack({random_pose(gen), random_pose(gen)}).to(torch::kFloat);
  auto K = intrinsics(2, 9, 9, 4.5, 3.5);
  auto src = torch::rand({2, 3, 8, 10}, gen).set_requires_grad(true);
  auto depth_src = random_depth(2, 8, 10, gen);
  auto labels = torch::randint(0, 5, {2, 8, 10}, gen, torch::kLong);
  auto feats = torch::randn({3, 2, 4, 8, 10}, gen).set_requires_grad(true);
  auto fvalid = torch::rand({3, 2, 8, 10}, gen) > 0.3;
  auto out =
      loaded.forward({depth, T, K, src, depth_src, labels, feats, fvalid}).toTuple()->elements();

  auto [grid, valid] = ops::depth_warp_grid(depth, T, K, K, 8, 10, depth_src, 0.05);
  EXPECT_TRUE(torch::equal(out[0].toTensor(), ops::warp_bilinear(src, grid, valid)));
  EXPECT_TRUE(torch::equal(out[1].toTensor(), std::get<0>(ops::pool_grid(grid, valid, 2))));
  EXPECT_TRUE(torch::equal(out[3].toTensor(), std::get<0>(ops::view_max_pool(feats, fvalid))));
  EXPECT_TRUE(torch::equal(out[5].toTensor(), ops::stochastic_label_pool(labels, 2, 0, 7)));

  auto loss = out[0].toTensor().sum() + out[3].toTensor().sum();
  auto grads = torch::autograd::grad({loss}, {src, feats});
  // d sum(warp) / d src = total bilinear weight landing on each source pixel.
  EXPECT_NEAR(grads[0].sum().item<double>(), valid.sum().item<double>() * 3, 1e-3);
  // Each pooled element sends exactly one unit of gradient to one view.
  EXPECT_NEAR(grads[1].sum().item<double>(),
              (std::get<1>(ops::view_max_pool(feats, fvalid)) >= 0).sum().item<double>(), 1e-6);
}

}  // namespace
}  // namespace mvcnet::test
