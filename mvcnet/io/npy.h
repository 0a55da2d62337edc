#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

namespace mvcnet::io {

// A float32 tensor as a NumPy .npy file (format 1.0, C order), written atomically:
// numpy.load(path) gives the array with the tensor's shape.
void write_npy(const std::string& path, const torch::Tensor& tensor);

// A .npy file of float32 ('<f4', C order, version 1.0 to 3.0), as write_npy and NumPy write
// it. Another dtype or order, a shape that disagrees with the data, or a truncated file is
// an error naming the file.
struct NpyFloats {
  std::vector<int64_t> shape;
  std::vector<float> values;
};
NpyFloats read_npy_floats(const std::string& path);

}  // namespace mvcnet::io
