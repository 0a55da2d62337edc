#pragma once

#include <string>

#include "mvcnet/model/fusenet.h"

namespace mvcnet::model {

// Copies an ImageNet VGG16 state dict, saved by Python's torch.save in torchvision's
// layout (features.{0,2,5,...,28}.weight/bias), into both encoders: the depth
// branch's conv1_1 is the mean of the RGB conv1_1 kernel over its input channels.
// Decoder and heads keep their He initialisation. Needs width 1. Throws
// std::runtime_error naming the file and the missing or mis-shaped key.
void load_vgg16(FuseNet& net, const std::string& path);

}  // namespace mvcnet::model
