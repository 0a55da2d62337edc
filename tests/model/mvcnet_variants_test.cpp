#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model_fixtures.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/mvcnet.h"

namespace mvcnet::test {
namespace {

using model::MVCNet;

double grad_norm(const std::vector<torch::Tensor>& params) {
  double s = 0;
  for (const auto& p : params)
    if (p.grad().defined()) s += p.grad().abs().sum().item<double>();
  return s;
}

TEST(MVCNetVariants, LossIsFiniteAndGradientsReachBothEncodersAndTheDecoder) {
  for (const auto& v : model::variants()) {
    torch::manual_seed(0);
    MVCNet m(model::FuseNet(tiny_options(5, 0.5)), v);
    auto batch = make_batch(2, 2, 32, 48, 5, /*identical=*/false);
    auto out = m->forward(batch);
    ASSERT_TRUE(std::isfinite(out.loss.item<double>())) << v.name;
    EXPECT_EQ(out.scale_losses.size(), 5u);
    EXPECT_EQ(out.predictions.size(), 5u);
    EXPECT_EQ(out.predictions.back().sizes(), torch::IntArrayRef({2, 5, 32, 48}));
    out.loss.backward();
    auto& net = m->net();
    EXPECT_GT(grad_norm(net->rgb_encoder()[0]->parameters()), 0) << v.name;
    EXPECT_GT(grad_norm(net->depth_encoder()[0]->parameters()), 0) << v.name;
    EXPECT_GT(grad_norm(net->decoder()[0]->parameters()), 0) << v.name;
    EXPECT_GT(grad_norm(net->decoder()[4]->parameters()), 0) << v.name;
  }
}

// train.memory_format channels_last: the network runs in NHWC (its outputs say so) and
// every variant's loss and gradients are the NCHW ones. Compared in float64, where the
// convolutions' other summation order is invisible (in float32 the gradients of the
// biases before BatchNorm, analytically 0, are pure rounding noise in either layout);
// the custom ops' NHWC kernels are bit-identical to NCHW in float32 (tests/ops).
TEST(MVCNetVariants, ChannelsLastGivesTheContiguousLossAndGradients) {
  for (const auto& v : model::variants()) {
    SCOPED_TRACE(v.name);
    auto batch = make_batch(2, 2, 32, 48, 5, /*identical=*/false);
    for (auto* t : {&batch.key_rgb, &batch.key_depth, &batch.key_K, &batch.frame_rgb,
                    &batch.frame_depth, &batch.T_frame_key, &batch.frame_K})
      *t = t->to(torch::kDouble);
    auto make = [&](bool channels_last) {
      torch::manual_seed(0);
      MVCNet m(model::FuseNet(tiny_options(5, 0.0)), v,
               model::LossOptions{{1, 1, 1, 1, 1}, {}, /*label_seed=*/5, nullptr});
      model::move_to(*m, torch::kCPU, torch::kDouble);
      if (channels_last) model::set_memory_format(*m, torch::MemoryFormat::ChannelsLast);
      return m;
    };
    auto nchw = make(false), nhwc = make(true);
    auto a = nchw->forward(batch), b = nhwc->forward(batch);
    EXPECT_EQ(b.predictions.back().suggest_memory_format(), torch::MemoryFormat::ChannelsLast);
    EXPECT_NEAR(b.loss.item<double>(), a.loss.item<double>(), 1e-12 * a.loss.item<double>());
    a.loss.backward();
    b.loss.backward();
    const auto pa = nchw->named_parameters(), pb = nhwc->named_parameters();
    double largest = 0;
    for (const auto& p : pa)
      largest = std::max(largest, p.value().grad().abs().max().item<double>());
    for (const auto& p : pa) {
      const auto& ga = p.value().grad();
      const auto& gb = pb[p.key()].grad();
      ASSERT_TRUE(gb.defined()) << p.key();
      EXPECT_LT((gb - ga).abs().max().item<double>(), 1e-10 * largest) << p.key();
    }
  }
}

TEST(MVCNetVariants, IdentityPosesAndIdenticalFramesGiveTheSingleViewAnswer) {
  torch::NoGradGuard no_grad;
  const int64_t F = 2;
  auto batch = make_batch(2, F, 32, 48, 5, /*identical=*/true);
  torch::manual_seed(3);
  model::FuseNet net(tiny_options(5, 0.5));
  net->eval();  // no dropout, BatchNorm running statistics: every view computes the same
  auto run = [&](const char* v) {
    MVCNet m(net, model::variant(v),
             model::LossOptions{{1, 1, 1, 1, 1}, {}, /*label_seed=*/5, nullptr});
    m->eval();
    return m->forward(batch);
  };
  auto mono = run("mono");
  auto bayes = run("bayesian");
  auto maxpool = run("maxpool");
  for (int64_t s = 0; s < 5; ++s) {
    const auto& key = mono.predictions[s];
    const double scale = key.abs().max().item<double>();
    EXPECT_TRUE(torch::allclose(bayes.predictions[s], key * double(1 + F), 1e-5, 1e-5 * scale))
        << "scale " << s << " max error "
        << (bayes.predictions[s] - key * double(1 + F)).abs().max();
    EXPECT_TRUE(torch::allclose(maxpool.predictions[s], key, 1e-5, 1e-5 * scale))
        << "scale " << s << " max error " << (maxpool.predictions[s] - key).abs().max();
  }
  // Same labels at every scale, so the MaxPool loss equals Mono's.
  EXPECT_NEAR(maxpool.loss.item<double>(), mono.loss.item<double>(), 1e-4);
}

TEST(MVCNetVariants, CoarseGridsOfTheIdentityPoseHitCoarsePixelCentres) {
  auto batch = make_batch(1, 1, 48, 64, 3, true);
  auto grids = model::keyframe_grids(batch, 0.05);
  for (int64_t s = 0; s < 5; ++s) {
    const int64_t f = model::scale_factor(s), h = 48 / f, w = 64 / f;
    auto xs = w > 1 ? torch::linspace(-1, 1, w) : torch::zeros({1});
    auto ys = h > 1 ? torch::linspace(-1, 1, h) : torch::zeros({1});
    EXPECT_TRUE(grids.valid[s].all().item<bool>()) << s;
    EXPECT_TRUE(
        torch::allclose(grids.grid[s][0].select(2, 0), xs.view({1, w}).expand({h, w}), 1e-5, 1e-5))
        << s;
    EXPECT_TRUE(
        torch::allclose(grids.grid[s][0].select(2, 1), ys.view({h, 1}).expand({h, w}), 1e-5, 1e-5))
        << s;
  }
}

TEST(MVCNetVariants, ATinyModelOverfitsOneSequence) {
  const int64_t H = 32, W = 32, K = 4;
  auto batch = make_batch(1, 2, H, W, K, /*identical=*/false, 7);
  // Labels that the colours explain: four quadrants, each its own class and colour.
  auto labels = torch::zeros({1, H, W}, torch::kLong);
  labels.slice(1, 0, H / 2).slice(2, 0, W / 2).fill_(1);
  labels.slice(1, 0, H / 2).slice(2, W / 2).fill_(2);
  labels.slice(1, H / 2).slice(2, 0, W / 2).fill_(3);
  labels.slice(1, H / 2).slice(2, W / 2).fill_(4);
  labels[0][5][5] = 0;  // a void pixel
  auto colours = torch::tensor({0.0f, 0.9f, 0.1f, 0.5f, 0.2f, 0.8f, 0.4f, 0.6f, 0.3f, 0.1f, 0.5f,
                                0.9f, 0.7f, 0.3f, 0.6f})
                     .view({5, 3});
  batch.key_labels = labels;
  batch.key_rgb = colours.index_select(0, labels.flatten())
                      .view({H, W, 3})
                      .permute({2, 0, 1})
                      .unsqueeze(0)
                      .contiguous();
  batch.frame_rgb = batch.key_rgb.unsqueeze(1).repeat({1, 2, 1, 1, 1});
  for (const auto& v : model::variants()) {
    torch::manual_seed(11);
    MVCNet m(model::FuseNet(tiny_options(K, 0.0)), v,
             model::LossOptions{{1, 1, 1, 1, 1}, {}, 3, nullptr});
    torch::optim::Adam opt(m->parameters(), torch::optim::AdamOptions(1e-2));
    double first = 0, last = 0;
    for (int step = 0; step < 150; ++step) {
      opt.zero_grad();
      auto out = m->forward(batch);
      out.loss.backward();
      opt.step();
      if (step == 0) first = out.loss.item<double>();
      last = out.loss.item<double>();
    }
    EXPECT_LT(last, 0.1 * first) << v.name << ": loss " << first << " -> " << last;
  }
}

TEST(MVCNetVariants, MalformedBatchesNameTheField) {
  MVCNet m(model::FuseNet(tiny_options()), model::variant("maxpool"));
  auto batch = make_batch(1, 2, 16, 16, 5, true);
  batch.T_frame_key = torch::eye(4).repeat({1, 3, 1, 1});
  try {
    m->forward(batch);
    ADD_FAILURE() << "accepted";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("T_frame_key"), std::string::npos) << e.what();
  }
  auto no_frames = make_batch(1, 1, 16, 16, 5, true);
  no_frames.frame_rgb = torch::Tensor();
  EXPECT_THROW(m->forward(no_frames), c10::Error);
  EXPECT_THROW(model::variant("max-pool"), std::invalid_argument);
}

// model.keyframe_loss: the keyframe's own scores join the fused prediction's cross
// entropy. Both are scored against the same labels (same labelled pixels), so at every
// scale the loss is the mean of the fused-only loss and Mono's keyframe loss; with
// eval-mode batch norm and no dropout the keyframe scores are Mono's exactly.
TEST(MVCNetVariants, TheKeyframeLossIsTheMeanOfTheFusedAndTheKeyframesCrossEntropy) {
  torch::NoGradGuard no_grad;
  auto batch = make_batch(2, 2, 32, 48, 5, /*identical=*/false);
  torch::manual_seed(4);
  model::FuseNet net(tiny_options(5, 0.0));
  net->eval();
  auto run = [&](const char* v, bool keyframe_loss) {
    model::LossOptions loss{{1, 1, 1, 1, 1}, {}, /*label_seed=*/5, nullptr};
    loss.keyframe_loss = keyframe_loss;
    MVCNet m(net, model::variant(v), loss);
    m->eval();
    return m->forward(batch);
  };
  const auto mono = run("mono", false);
  for (const char* v : {"bayesian", "maxpool"}) {
    SCOPED_TRACE(v);
    const auto off = run(v, false), on = run(v, true);
    for (int64_t s = 0; s < 5; ++s) {
      const double expected =
          0.5 * (off.scale_losses[s].item<double>() + mono.scale_losses[s].item<double>());
      EXPECT_NEAR(on.scale_losses[s].item<double>(), expected, 1e-5 * std::abs(expected))
          << "scale " << s;
      // The prediction reported is still the fused one.
      EXPECT_TRUE(torch::equal(on.predictions[s], off.predictions[s]));
    }
    // The term changes the loss: the test above can fail.
    EXPECT_GT(std::abs(on.loss.item<double>() - off.loss.item<double>()), 1e-4);
  }
}

// Frozen batch norm (fine-tuning): in training mode the network computes what it does
// in eval mode, leaves the running statistics alone, and still passes gradients to the
// batch norms' affine parameters.
TEST(MVCNetVariants, FrozenBatchNormNormalisesWithTheRunningStatisticsInTraining) {
  torch::manual_seed(5);
  model::FuseNet net(tiny_options(5, 0.0));
  const auto rgb = torch::rand({2, 3, 32, 48}), depth = smooth_depth(2, 32, 48);
  net->train();
  net->forward(rgb * 0.5, depth * 1.5);  // running statistics away from their start
  net->eval();
  torch::Tensor reference;
  {
    torch::NoGradGuard no_grad;
    reference = net->forward(rgb, depth).scores.back().clone();
  }
  std::vector<torch::Tensor> stats;
  for (const auto& b : net->named_buffers())
    if (b.key().find("running_") != std::string::npos) stats.push_back(b.value().clone());
  net->train();
  net->freeze_batch_norm(true);
  const auto out = net->forward(rgb, depth).scores.back();
  EXPECT_TRUE(torch::allclose(out, reference, 1e-5, 1e-5)) << (out - reference).abs().max();
  out.sum().backward();
  size_t i = 0;
  for (const auto& b : net->named_buffers()) {
    if (b.key().find("running_") != std::string::npos) {
      EXPECT_TRUE(torch::equal(b.value(), stats[i++])) << b.key();
    }
  }
  const auto& bn = net->rgb_encoder()[0]->norms()[0];
  ASSERT_TRUE(bn->weight.grad().defined());
  EXPECT_GT(bn->weight.grad().abs().sum().item<double>(), 0);
  // Unfrozen, training mode uses the batch's statistics: another answer.
  net->freeze_batch_norm(false);
  torch::NoGradGuard no_grad;
  EXPECT_FALSE(torch::allclose(net->forward(rgb, depth).scores.back(), reference, 1e-3, 1e-3));
}

}  // namespace
}  // namespace mvcnet::test
