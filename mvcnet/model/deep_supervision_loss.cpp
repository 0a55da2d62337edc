#include "mvcnet/model/deep_supervision_loss.h"

#include <algorithm>
#include <mutex>
#include <stdexcept>

#include <ATen/CPUGeneratorImpl.h>

#include "mvcnet/model/fusenet_options.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::model {
namespace {

// SplitMix64's finaliser (Steele, Lea, Flood 2014).
uint64_t mix(uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace

std::vector<torch::Tensor> labels_per_scale(const torch::Tensor& labels, int64_t seed,
                                            int64_t first_image) {
  uint64_t key = uint64_t(seed);
  if (seed < 0) {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    key = at::check_generator<at::CPUGeneratorImpl>(gen)->random64();
  }
  std::vector<torch::Tensor> out;
  for (int64_t s = 0; s < kNumScales; ++s) {
    const int64_t f = scale_factor(s);
    if (f == 1) {
      out.push_back(labels);
      continue;
    }
    std::vector<torch::Tensor> images;
    for (int64_t n = 0; n < labels.size(0); ++n) {
      // Distinct seeds per image and scale, so that no two draw from the same stream.
      const uint64_t image_key = mix(mix(key ^ uint64_t(first_image + n)) + uint64_t(s));
      images.push_back(
          ops::stochastic_label_pool(labels.narrow(0, n, 1), f, 0, int64_t(image_key >> 1)));
    }
    out.push_back(images.empty() ? ops::stochastic_label_pool(labels, f, 0, 0)
                                 : torch::cat(images));
  }
  return out;
}

CrossEntropyTerms masked_cross_entropy_terms(const torch::Tensor& scores,
                                             const torch::Tensor& labels,
                                             const torch::Tensor& class_weights) {
  TORCH_CHECK(scores.dim() == 4 && labels.dim() == 3 && scores.size(0) == labels.size(0) &&
                  scores.size(2) == labels.size(1) && scores.size(3) == labels.size(2),
              "masked_cross_entropy: scores [N,K,h,w] and labels [N,h,w] disagree: ",
              scores.sizes(), " vs ", labels.sizes());
  TORCH_CHECK(labels.scalar_type() == torch::kLong, "masked_cross_entropy: labels must be int64");
  const int64_t K = scores.size(1);
  TORCH_CHECK(labels.numel() == 0 || labels.max().item<int64_t>() <= K,
              "masked_cross_entropy: label ", labels.numel() ? labels.max().item<int64_t>() : 0,
              " exceeds the number of classes ", K);
  const auto target = labels - 1;  // void (0) -> -1, ignored
  const auto valid = target >= 0;
  auto opts =
      torch::nn::functional::CrossEntropyFuncOptions().ignore_index(-1).reduction(torch::kSum);
  CrossEntropyTerms t;
  if (class_weights.defined()) {
    const auto w = class_weights.to(scores.options());
    opts.weight(w);
    t.weight = w.index({target.masked_select(valid)}).sum().to(torch::kDouble);
  } else {
    t.weight = valid.sum().to(torch::kDouble);
  }
  // No labelled pixel: 0, still connected to the graph.
  t.sum = valid.any().item<bool>() ? torch::nn::functional::cross_entropy(scores, target, opts)
                                   : scores.sum() * 0.0;
  return t;
}

torch::Tensor masked_cross_entropy(const torch::Tensor& scores, const torch::Tensor& labels,
                                   const torch::Tensor& class_weights) {
  const auto t = masked_cross_entropy_terms(scores, labels, class_weights);
  const double w = t.weight.item<double>();
  return w > 0 ? t.sum / w : t.sum * 0.0;
}

ScaleLosses deep_supervision_loss(const std::vector<torch::Tensor>& scores,
                                  const std::vector<torch::Tensor>& labels,
                                  const LossOptions& options) {
  TORCH_CHECK(scores.size() == labels.size() && scores.size() == options.scale_weights.size(),
              "deep_supervision_loss: ", scores.size(), " score maps, ", labels.size(),
              " label maps and ", options.scale_weights.size(), " scale weights");
  std::vector<torch::Tensor> sums, weights;
  for (size_t s = 0; s < scores.size(); ++s) {
    auto t = masked_cross_entropy_terms(scores[s], labels[s], options.class_weights);
    sums.push_back(t.sum);
    weights.push_back(t.weight);
  }
  auto weight = torch::stack(weights).cpu();
  double replicas = 1;
  if (options.replicas) {
    options.replicas->sum(weight);
    replicas = double(options.replicas->size());
  }
  ScaleLosses out;
  for (size_t s = 0; s < scores.size(); ++s) {
    const double w = weight[int64_t(s)].item<double>();
    out.scales.push_back(w > 0 ? sums[s] * (replicas / w) : sums[s] * 0.0);
    auto term = out.scales.back() * options.scale_weights[s];
    out.total = out.total.defined() ? out.total + term : term;
  }
  return out;
}

torch::Tensor median_frequency_weights(const std::vector<double>& pixel_counts,
                                       const std::vector<double>& image_pixels) {
  if (pixel_counts.size() != image_pixels.size())
    throw std::invalid_argument(
        "median_frequency_weights: pixel_counts and image_pixels differ in length");
  std::vector<double> freq(pixel_counts.size(), 0.0), present;
  for (size_t c = 0; c < freq.size(); ++c)
    if (pixel_counts[c] > 0 && image_pixels[c] > 0) {
      freq[c] = pixel_counts[c] / image_pixels[c];
      present.push_back(freq[c]);
    }
  if (present.empty()) throw std::invalid_argument("median_frequency_weights: no class is present");
  std::sort(present.begin(), present.end());
  const size_t m = present.size();
  const double median = m % 2 ? present[m / 2] : 0.5 * (present[m / 2 - 1] + present[m / 2]);
  auto w = torch::zeros({int64_t(freq.size())}, torch::kFloat);
  for (size_t c = 0; c < freq.size(); ++c)
    if (freq[c] > 0) w[c] = median / freq[c];
  return w;
}

}  // namespace mvcnet::model
