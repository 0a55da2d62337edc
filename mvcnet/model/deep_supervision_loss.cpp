#include "mvcnet/model/deep_supervision_loss.h"

#include <algorithm>
#include <stdexcept>

#include "mvcnet/model/fusenet_options.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::model {

std::vector<torch::Tensor> labels_per_scale(const torch::Tensor& labels, int64_t seed) {
  std::vector<torch::Tensor> out;
  for (int64_t s = 0; s < kNumScales; ++s) {
    const int64_t f = scale_factor(s);
    // Distinct seeds per scale, so scales are not drawn from the same stream.
    const int64_t scale_seed = seed < 0 ? -1 : seed * 8 + s;
    out.push_back(f == 1 ? labels : ops::stochastic_label_pool(labels, f, 0, scale_seed));
  }
  return out;
}

torch::Tensor masked_cross_entropy(const torch::Tensor& scores, const torch::Tensor& labels,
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
  auto target = labels - 1;  // void (0) -> -1, ignored
  if ((target >= 0).any().item<bool>() == false) return scores.sum() * 0.0;
  auto opts = torch::nn::functional::CrossEntropyFuncOptions().ignore_index(-1);
  if (class_weights.defined()) opts.weight(class_weights.to(scores.options()));
  return torch::nn::functional::cross_entropy(scores, target, opts);
}

ScaleLosses deep_supervision_loss(const std::vector<torch::Tensor>& scores,
                                  const std::vector<torch::Tensor>& labels,
                                  const LossOptions& options) {
  TORCH_CHECK(scores.size() == labels.size() && scores.size() == options.scale_weights.size(),
              "deep_supervision_loss: ", scores.size(), " score maps, ", labels.size(),
              " label maps and ", options.scale_weights.size(), " scale weights");
  ScaleLosses out;
  for (size_t s = 0; s < scores.size(); ++s) {
    out.scales.push_back(masked_cross_entropy(scores[s], labels[s], options.class_weights));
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
