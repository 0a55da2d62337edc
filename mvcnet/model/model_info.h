#pragma once

#include <string>
#include <vector>

#include "mvcnet/model/fusenet_options.h"

namespace mvcnet::model {

// What a trained model needs besides its weights: the architecture, the classes, the
// input resolution it was trained at and how views are fused.
struct ModelInfo {
  FuseNetOptions options;
  std::vector<std::string> class_names;  // K names, for scores 0..K-1 (labels 1..K)
  int64_t height = 240, width = 320;
  double occlusion_tol = 0.05;
  std::string variant = "mono";  // the name of a row of model::variants() it was trained as

  void validate() const;  // throws std::invalid_argument naming the field
};

// The 13 classes in the project's order (shared/data/README.md, alphabetical: the order
// of the public 13-class label files), and NYUDv2's 40.
const std::vector<std::string>& nyu13_class_names();

}  // namespace mvcnet::model
