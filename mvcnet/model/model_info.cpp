#include "mvcnet/model/model_info.h"

#include <stdexcept>

#include "mvcnet/model/variants.h"

namespace mvcnet::model {

void ModelInfo::validate() const {
  options.validate();
  if (static_cast<int64_t>(class_names.size()) != options.num_classes)
    throw std::invalid_argument("ModelInfo.class_names: " + std::to_string(class_names.size()) +
                                " names for " + std::to_string(options.num_classes) + " classes");
  if (height < 1 || width < 1)
    throw std::invalid_argument("ModelInfo.height/width must be positive, got " +
                                std::to_string(height) + "x" + std::to_string(width));
  if (!(occlusion_tol >= 0)) throw std::invalid_argument("ModelInfo.occlusion_tol must be >= 0");
  try {
    model::variant(variant);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("ModelInfo.variant: ") + e.what());
  }
}

const std::vector<std::string>& nyu13_class_names() {
  static const std::vector<std::string> names{"bed",       "books",   "ceiling", "chair", "floor",
                                              "furniture", "objects", "picture", "sofa",  "table",
                                              "tv",        "wall",    "window"};
  return names;
}

}  // namespace mvcnet::model
