#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mvcnet/model/deep_supervision_loss.h"

namespace mvcnet::test {
namespace {

TEST(DeepSupervisionLoss, MaskedCrossEntropyIgnoresVoidAndAveragesValidPixels) {
  // Two pixels with labels 1 and 2 (scores 0 and 1), one void pixel.
  auto scores = torch::tensor({2.0f, 0.0f, 5.0f, 0.0f, 1.0f, -5.0f}).view({1, 2, 1, 3});
  auto labels = torch::tensor({1, 2, 0}, torch::kLong).view({1, 1, 3});
  const double l0 = -std::log(std::exp(2.0) / (std::exp(2.0) + std::exp(0.0)));
  const double l1 = -std::log(std::exp(1.0) / (std::exp(0.0) + std::exp(1.0)));
  EXPECT_NEAR(model::masked_cross_entropy(scores, labels).item<double>(), (l0 + l1) / 2, 1e-6);
  auto w = torch::tensor({1.0f, 3.0f});
  EXPECT_NEAR(model::masked_cross_entropy(scores, labels, w).item<double>(), (l0 + 3 * l1) / 4,
              1e-6);
  auto all_void = torch::zeros({1, 1, 3}, torch::kLong);
  auto s = scores.clone().set_requires_grad(true);
  auto zero = model::masked_cross_entropy(s, all_void);
  EXPECT_EQ(zero.item<double>(), 0.0);
  zero.backward();  // still part of the graph
  EXPECT_TRUE(s.grad().defined());
  EXPECT_THROW(model::masked_cross_entropy(scores, torch::full({1, 1, 3}, 3, torch::kLong)),
               c10::Error);
}

TEST(DeepSupervisionLoss, WeightedSumOverScalesWithPooledLabels) {
  auto labels = torch::randint(0, 4, {2, 32, 48}, torch::kLong);
  auto per_scale = model::labels_per_scale(labels, 1);
  ASSERT_EQ(per_scale.size(), 5u);
  EXPECT_EQ(per_scale[0].sizes(), torch::IntArrayRef({2, 2, 3}));
  EXPECT_TRUE(torch::equal(per_scale[4], labels));
  std::vector<torch::Tensor> scores;
  for (const auto& l : per_scale) scores.push_back(torch::randn({2, 3, l.size(1), l.size(2)}));
  model::LossOptions o;
  o.scale_weights = {0.5, 1, 1, 2, 1};
  auto loss = model::deep_supervision_loss(scores, per_scale, o);
  double expected = 0;
  for (int s = 0; s < 5; ++s)
    expected +=
        o.scale_weights[s] * model::masked_cross_entropy(scores[s], per_scale[s]).item<double>();
  EXPECT_NEAR(loss.total.item<double>(), expected, 1e-5);
}

TEST(DeepSupervisionLoss, PooledLabelsDependOnTheImagesGlobalIndexNotOnTheSplit) {
  auto labels = torch::randint(0, 5, {4, 32, 48}, torch::kLong);
  const auto whole = model::labels_per_scale(labels, 7);
  const auto head = model::labels_per_scale(labels.slice(0, 0, 1), 7, 0);
  const auto tail = model::labels_per_scale(labels.slice(0, 1), 7, 1);
  for (int s = 0; s < 5; ++s)
    EXPECT_TRUE(torch::equal(torch::cat({head[s], tail[s]}), whole[s])) << s;
  // The index matters: the same image as image 0 and as image 1 pools differently.
  const auto shifted = model::labels_per_scale(labels.slice(0, 0, 1), 7, 1);
  EXPECT_FALSE(torch::equal(shifted[1], head[1]));
}

TEST(DeepSupervisionLoss, ReplicasNormaliseByTheLabelledWeightOfTheWholeBatch) {
  // Two replicas whose batches together weigh 3 times this one's: each replica's loss
  // is its cross-entropy sum over the whole batch's weight, times the 2 replicas.
  struct Tripling : model::ReplicaGroup {
    int64_t size() const override { return 2; }
    void sum(torch::Tensor& t) override { t.mul_(3); }
  };
  auto labels = torch::randint(0, 4, {2, 32, 48}, torch::kLong);
  auto per_scale = model::labels_per_scale(labels, 1);
  std::vector<torch::Tensor> scores;
  for (const auto& l : per_scale) scores.push_back(torch::randn({2, 3, l.size(1), l.size(2)}));
  model::LossOptions o;
  const double local = model::deep_supervision_loss(scores, per_scale, o).total.item<double>();
  o.replicas = std::make_shared<Tripling>();
  const double shared = model::deep_supervision_loss(scores, per_scale, o).total.item<double>();
  EXPECT_NEAR(shared, local * 2 / 3, 1e-5);  // sum / (3 w) * 2
  const auto t = model::masked_cross_entropy_terms(scores[4], per_scale[4]);
  EXPECT_EQ(t.weight.item<double>(), (per_scale[4] > 0).sum().item<double>());
}

TEST(DeepSupervisionLoss, MedianFrequencyWeights) {
  // freq = {100/1000, 50/1000, 10/500} = {0.1, 0.05, 0.02}; class 4 absent; median 0.05.
  auto w = model::median_frequency_weights({100, 50, 10, 0}, {1000, 1000, 500, 0});
  EXPECT_TRUE(torch::allclose(w, torch::tensor({0.5f, 1.0f, 2.5f, 0.0f})));
  EXPECT_THROW(model::median_frequency_weights({0, 0}, {0, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace mvcnet::test
