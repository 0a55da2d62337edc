#include "fusenet_options.h"

#include <cmath>
#include <stdexcept>

namespace mvcnet::model {

int64_t FuseNetOptions::channels(int64_t full) const {
  return std::max<int64_t>(1, std::lround(double(full) * width));
}

void FuseNetOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("FuseNetOptions." + field + ": " + what);
  };
  if (num_classes < 1) fail("num_classes", "must be >= 1, got " + std::to_string(num_classes));
  if (!(width > 0 && width <= 4)) fail("width", "must be in (0, 4], got " + std::to_string(width));
  if (fused_blocks < 1 || fused_blocks > 5)
    fail("fused_blocks", "must be in 1..5, got " + std::to_string(fused_blocks));
  if (!(dropout >= 0 && dropout < 1))
    fail("dropout", "must be in [0, 1), got " + std::to_string(dropout));
  for (double s : rgb_std)
    if (!(s > 0)) fail("rgb_std", "must be positive");
  if (!(max_depth > 0)) fail("max_depth", "must be positive, got " + std::to_string(max_depth));
}

std::string to_string(DepthNormalization n) {
  return n == DepthNormalization::kScale ? "scale" : "minmax";
}

DepthNormalization depth_normalization_from_string(const std::string& s) {
  if (s == "scale") return DepthNormalization::kScale;
  if (s == "minmax") return DepthNormalization::kMinMax;
  throw std::invalid_argument("depth normalization must be 'scale' or 'minmax', got '" + s + "'");
}

}  // namespace mvcnet::model
