// Data-parallel replicas must stay bit-identical (same start, same averaged gradients,
// same optimiser steps): a check that they are, for the points where a run writes
// its state.
#pragma once

#include <torch/types.h>

#include <string>
#include <utility>
#include <vector>

#include "mvcnet/dist/world.h"

namespace mvcnet::dist {

// A 64-bit digest of a tensor's bytes (its CPU, contiguous copy), dtype and shape.
uint64_t digest(const torch::Tensor& t);

// Throws on every rank when some rank's tensors differ from rank 0's in any bit, naming
// the first differing tensor and the ranks. `what` says where in the run this is.
void check_replicas_identical(World& world,
                              const std::vector<std::pair<std::string, torch::Tensor>>& named,
                              const std::string& what);

}  // namespace mvcnet::dist
