#include "mvcnet/train/validation.h"

#include <algorithm>

#include "mvcnet/data/image_tensor.h"

namespace mvcnet::train {

torch::Tensor predict_labels(model::FuseNet& net, const torch::Tensor& rgb,
                             const torch::Tensor& depth) {
  return net->forward(rgb, depth).scores.back().argmax(1) + 1;
}

eval::ConfusionMatrix validate_keyframes(model::FuseNet& net, const data::SequenceDataset& d,
                                         int64_t limit, int64_t batch, const torch::Device& device,
                                         int64_t rank, int64_t ranks) {
  eval::ConfusionMatrix confusion(net->options().num_classes);
  const bool was_training = net->is_training();
  net->eval();
  torch::NoGradGuard no_grad;
  const int64_t n = limit > 0 ? std::min(limit, d.size()) : d.size();
  std::vector<int64_t> mine;
  for (int64_t i = rank; i < n; i += ranks) mine.push_back(i);
  for (size_t b = 0; b < mine.size(); b += size_t(batch)) {
    std::vector<torch::Tensor> rgb, depth, labels;
    for (size_t k = b; k < std::min(mine.size(), b + size_t(batch)); ++k) {
      const int64_t i = mine[k];
      auto v = d.keyframe(i);
      rgb.push_back(v.rgb);
      depth.push_back(v.depth);
      labels.push_back(v.labels);
    }
    const auto dtype = net->parameters().front().scalar_type();
    const auto pred = predict_labels(net, torch::stack(rgb).to(device, dtype),
                                     torch::stack(depth).to(device, dtype))
                          .cpu();
    for (size_t k = 0; k < labels.size(); ++k)
      confusion.add(data::label_image(pred[int64_t(k)]), data::label_image(labels[k]));
  }
  net->train(was_training);
  return confusion;
}

}  // namespace mvcnet::train
