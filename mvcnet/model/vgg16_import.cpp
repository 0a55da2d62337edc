#include "mvcnet/model/vgg16_import.h"

#include <torch/csrc/jit/serialization/pickle.h>

#include <fstream>
#include <iterator>
#include <stdexcept>

namespace mvcnet::model {
namespace {

// torchvision's vgg16 "features" indices of the 13 convolutions, in order.
constexpr int kConvIndices[13] = {0, 2, 5, 7, 10, 12, 14, 17, 19, 21, 24, 26, 28};

torch::Tensor get(const c10::Dict<c10::IValue, c10::IValue>& dict, const std::string& key,
                  torch::IntArrayRef shape, const std::string& path) {
  auto it = dict.find(key);
  if (it == dict.end())
    throw std::runtime_error("VGG16 weights " + path + ": missing key '" + key + "'");
  if (!it->value().isTensor())
    throw std::runtime_error("VGG16 weights " + path + ": '" + key + "' is not a tensor");
  auto t = it->value().toTensor();
  if (t.sizes() != shape)
    throw std::runtime_error("VGG16 weights " + path + ": '" + key + "' has shape " +
                             c10::str(t.sizes()) + ", expected " + c10::str(shape));
  return t.to(torch::kFloat);
}

}  // namespace

void load_vgg16(FuseNet& net, const std::string& path) {
  if (net->options().width != 1.0)
    throw std::runtime_error("VGG16 weights " + path + ": the model has width " +
                             std::to_string(net->options().width) + "; VGG16 needs width 1");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("VGG16 weights " + path + ": cannot open the file");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  c10::IValue value;
  try {
    value = torch::pickle_load(bytes);
  } catch (const std::exception& e) {
    throw std::runtime_error("VGG16 weights " + path +
                             ": not a state dict written by torch.save (" + e.what() + ")");
  }
  if (!value.isGenericDict())
    throw std::runtime_error("VGG16 weights " + path +
                             ": expected a state dict (a dict of tensors)");
  const auto dict = value.toGenericDict();

  torch::NoGradGuard no_grad;
  int i = 0;
  for (size_t b = 0; b < net->rgb_encoder().size(); ++b) {
    auto& rgb_convs = net->rgb_encoder()[b]->convs();
    for (size_t j = 0; j < rgb_convs.size(); ++j, ++i) {
      const std::string key = "features." + std::to_string(kConvIndices[i]);
      auto& conv = rgb_convs[j];
      auto w = get(dict, key + ".weight", conv->weight.sizes(), path);
      auto bias = get(dict, key + ".bias", conv->bias.sizes(), path);
      conv->weight.copy_(w);
      conv->bias.copy_(bias);
      if (b < net->depth_encoder().size()) {
        auto& dconv = net->depth_encoder()[b]->convs()[j];
        dconv->weight.copy_(b == 0 && j == 0 ? w.mean(1, /*keepdim=*/true) : w);
        dconv->bias.copy_(bias);
      }
    }
  }
}

}  // namespace mvcnet::model
