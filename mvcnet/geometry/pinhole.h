#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace mvcnet::geometry {

// Pinhole intrinsics of an image of width x height pixels (OpenCV convention: x right,
// y down, pixel centres at integer coordinates).
struct Pinhole {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int64_t width = 0, height = 0;

  // The same camera for an image resized to new_width x new_height (pixel centres
  // stay pixel centres).
  Pinhole resized(int64_t new_width, int64_t new_height) const {
    const double sx = double(new_width) / double(width), sy = double(new_height) / double(height);
    return {fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5, new_width, new_height};
  }
  void validate(const std::string& where) const {
    if (!(fx > 0 && fy > 0) || width < 1 || height < 1)
      throw std::invalid_argument(where + ": camera needs fx, fy > 0 and a positive size, got fx=" +
                                  std::to_string(fx) + " fy=" + std::to_string(fy) + " size " +
                                  std::to_string(width) + "x" + std::to_string(height));
  }
};

}  // namespace mvcnet::geometry
