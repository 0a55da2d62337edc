#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace mvcnet::geometry {

// Pinhole intrinsics of an image of width x height pixels (OpenCV convention: x right,
// y down, pixel centres at integer coordinates).
struct Pinhole {
  // Larger than any RGB-D camera's image; keeps width * height * channels far from
  // overflowing the int sizes OpenCV and the kernels use.
  static constexpr int64_t kMaxSize = 65536;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int64_t width = 0, height = 0;

  // The same camera for an image resized to new_width x new_height (pixel centres
  // stay pixel centres).
  Pinhole resized(int64_t new_width, int64_t new_height) const {
    const double sx = double(new_width) / double(width), sy = double(new_height) / double(height);
    return {fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5, new_width, new_height};
  }
  void validate(const std::string& where) const {
    // NaN fails every comparison; an infinite focal length or centre projects nowhere.
    if (!(fx > 0 && fy > 0 && std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) &&
          std::isfinite(cy)) ||
        width < 1 || height < 1 || width > kMaxSize || height > kMaxSize)
      throw std::invalid_argument(
          where + ": camera needs finite fx, fy > 0, finite cx, cy and a size of 1 to " +
          std::to_string(kMaxSize) + " pixels, got fx=" + std::to_string(fx) +
          " fy=" + std::to_string(fy) + " cx=" + std::to_string(cx) + " cy=" + std::to_string(cy) +
          " size " + std::to_string(width) + "x" + std::to_string(height));
  }
};

}  // namespace mvcnet::geometry
