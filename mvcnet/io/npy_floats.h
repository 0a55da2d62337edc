// .npy files of float32 without LibTorch (mvcnet-map's class probabilities).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace mvcnet::io {

// A .npy file of float32 ('<f4', C order, version 1.0 to 3.0), as write_npy and NumPy write
// it. Another dtype or order, a shape that disagrees with the data, or a truncated file is
// an error naming the file.
struct NpyFloats {
  std::vector<int64_t> shape;
  std::vector<float> values;
};
NpyFloats read_npy_floats(const std::string& path);
// Writes float32 values of `shape` (C order) as .npy version 1.0, atomically.
void write_npy_floats(const std::string& path, const std::vector<int64_t>& shape,
                      const std::vector<float>& values);

}  // namespace mvcnet::io
