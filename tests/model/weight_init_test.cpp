// model.init (fine-tuning): weights from a checkpoint or a plain export into a fresh
// network, tensor by tensor, and clear errors when the architecture or classes differ.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <functional>

#include "model_fixtures.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/torchscript_export.h"
#include "mvcnet/model/weight_init.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kH = 32, kW = 48;

model::ModelInfo info_with(int64_t classes, double width = 0.0625) {
  model::ModelInfo info;
  info.options = tiny_options(classes, 0.2);
  info.options.width = width;
  for (int64_t c = 0; c < classes; ++c) info.class_names.push_back("class" + std::to_string(c + 1));
  info.height = kH;
  info.width = kW;
  return info;
}

// A seeded network whose batch norms have moved statistics (trained-looking buffers).
model::FuseNet trained_net(const model::ModelInfo& info, uint64_t seed) {
  torch::manual_seed(int64_t(seed));
  model::FuseNet net(info.options);
  net->forward(torch::rand({2, 3, kH, kW}), smooth_depth(2, kH, kW));
  return net;
}

// Every parameter and buffer of `a` equals `b`'s, bit for bit (or, with expect_equal
// false, at least one differs).
bool same_tensors(model::FuseNet& a, model::FuseNet& b) {
  const auto pa = a->named_parameters(), pb = b->named_parameters();
  const auto ba = a->named_buffers(), bb = b->named_buffers();
  bool same = pa.size() == pb.size() && ba.size() == bb.size();
  for (const auto& p : pa) same = same && torch::equal(p.value(), pb[p.key()]);
  for (const auto& p : ba) same = same && torch::equal(p.value(), bb[p.key()]);
  return same;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

fs::path scratch() {
  const auto d = fs::temp_directory_path() / "mvcnet_weight_init_test";
  fs::create_directories(d);
  return d;
}

TEST(WeightInit, CheckpointAndPlainExportRoundTripEveryTensor) {
  const auto info = info_with(13);
  auto trained = trained_net(info, 1);
  const auto ckpt = (scratch() / "trained.ckpt").string();
  const auto plain = (scratch() / "trained_plain.pt").string();
  model::save_model_checkpoint(ckpt, trained, info);
  model::save_torchscript(trained, info, plain, model::InferenceGraph::plain);
  for (const auto& file : {ckpt, plain}) {
    auto fresh = trained_net(info, 2);
    ASSERT_FALSE(same_tensors(fresh, trained)) << "the test needs differing starts";
    const int64_t n = model::init_weights_from(fresh, info, file);
    EXPECT_EQ(n, int64_t(fresh->named_parameters().size() + fresh->named_buffers().size()));
    EXPECT_TRUE(same_tensors(fresh, trained)) << file;
  }
  // Another variant and resolution take the weights: fine-tuning changes only those.
  auto other = info_with(13);
  other.variant = "maxpool";
  other.height = 2 * kH;
  auto fresh = trained_net(other, 3);
  model::init_weights_from(fresh, other, ckpt);
  EXPECT_TRUE(same_tensors(fresh, trained));
}

TEST(WeightInit, MismatchesAreNamedAndLeaveTheNetworkUnchanged) {
  const auto info = info_with(13);
  auto trained = trained_net(info, 1);
  const auto ckpt = (scratch() / "mismatch.ckpt").string();
  model::save_model_checkpoint(ckpt, trained, info);

  // Width: the first tensor whose shape differs is named with both shapes.
  const auto wide = info_with(13, 0.125);
  auto net = trained_net(wide, 4);
  auto before = trained_net(wide, 4);
  auto e = error_of([&] { model::init_weights_from(net, wide, ckpt); });
  EXPECT_NE(e.find(ckpt + ": tensor '"), std::string::npos) << e;
  EXPECT_NE(e.find("' is [4, 3, 3, 3] in the file, [8, 3, 3, 3] in the network being trained"),
            std::string::npos)
      << e;
  EXPECT_TRUE(same_tensors(net, before)) << "nothing is copied before every tensor is checked";

  // Classes: the names, though 13 heads would fit 13 other names too.
  auto renamed = info;
  renamed.class_names[4] = "lamp";
  auto net13 = trained_net(renamed, 4);
  e = error_of([&] { model::init_weights_from(net13, renamed, ckpt); });
  EXPECT_NE(e.find("trained for the classes [class1"), std::string::npos) << e;
  EXPECT_NE(e.find("class4, lamp, class6"), std::string::npos) << e;

  // Another depth input scaling: no tensor differs, the numbers the weights see do.
  auto far = info;
  far.options.max_depth = 20;
  auto net_far = trained_net(far, 4);
  e = error_of([&] { model::init_weights_from(net_far, far, ckpt); });
  EXPECT_NE(e.find("max depth 10.0"), std::string::npos) << e;
  EXPECT_NE(e.find("(model.depth_normalization, model.max_depth)"), std::string::npos) << e;

  // Another depth fusion: tensors one side lacks.
  auto sf2 = info;
  sf2.options.fused_blocks = 2;
  auto net_sf2 = trained_net(sf2, 4);
  e = error_of([&] { model::init_weights_from(net_sf2, sf2, ckpt); });
  EXPECT_NE(e.find("'depth3."), std::string::npos) << e;
  EXPECT_NE(e.find("which the network being trained lacks"), std::string::npos) << e;

  // A frozen export has no weights left to take.
  const auto frozen = (scratch() / "frozen.pt").string();
  model::save_torchscript(trained, info, frozen, model::InferenceGraph::frozen);
  auto net_f = trained_net(info, 4);
  e = error_of([&] { model::init_weights_from(net_f, info, frozen); });
  EXPECT_NE(e.find(frozen + ": a frozen export"), std::string::npos) << e;
  EXPECT_NE(e.find("mvcnet-export --plain"), std::string::npos) << e;

  // Neither kind of file.
  const auto text = (scratch() / "notes.pt").string();
  std::ofstream(text) << "not a model";
  e = error_of([&] { model::init_weights_from(net_f, info, text); });
  EXPECT_NE(e.find(text), std::string::npos) << e;
}

}  // namespace
}  // namespace mvcnet::test
