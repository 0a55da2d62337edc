#pragma once

#include <torch/torch.h>

#include <string>

namespace mvcnet::io {

// A float32 tensor as a NumPy .npy file (format 1.0, C order), written atomically:
// numpy.load(path) gives the array with the tensor's shape.
void write_npy(const std::string& path, const torch::Tensor& tensor);

}  // namespace mvcnet::io
