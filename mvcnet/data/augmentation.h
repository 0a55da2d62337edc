// Single-view augmentation as in the paper: a random scale in [0.8, 1.2], a random crop
// back to the network size (padding with void / missing depth when the scaled image is
// smaller) and a horizontal mirror, applied identically to colour, depth and labels.
// Multi-view batches are never augmented (the warps need the true geometry).
#pragma once

#include <cstdint>

#include "mvcnet/data/sequence_dataset.h"

namespace mvcnet::data {

struct AugmentOptions {
  double scale_min = 0.8, scale_max = 1.2;
  bool mirror = true;
};

// Deterministic for a given seed. The intrinsics follow the scale and the crop; a
// mirrored view gets cx' = W - 1 - cx (the image of a mirrored world).
View augment(const View& view, const AugmentOptions& options, uint64_t seed);

}  // namespace mvcnet::data
