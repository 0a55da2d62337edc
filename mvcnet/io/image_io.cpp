#include "mvcnet/io/image_io.h"

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"

namespace mvcnet::io {
namespace {

cv::Mat read(const std::string& path, int flags, const char* what) {
  if (!std::filesystem::is_regular_file(path))
    throw std::runtime_error(path + ": " + what + " file does not exist");
  cv::Mat m = cv::imread(path, flags);
  if (m.empty())
    throw std::runtime_error(path + ": cannot decode the " + std::string(what) +
                             " image (corrupt or not an image)");
  return m;
}

}  // namespace

cv::Mat read_color(const std::string& path) {
  cv::Mat m = read(path, cv::IMREAD_COLOR, "colour");
  return m;
}

cv::Mat read_depth(const std::string& path, double depth_scale) {
  cv::Mat raw = read(path, cv::IMREAD_ANYDEPTH, "depth");
  if (raw.depth() != CV_16U || raw.channels() != 1)
    throw std::runtime_error(path + ": depth must be a single-channel 16-bit image");
  cv::Mat metres;
  raw.convertTo(metres, CV_32F, 1.0 / depth_scale);
  return metres;
}

cv::Mat read_labels(const std::string& path) {
  cv::Mat m = read(path, cv::IMREAD_UNCHANGED, "label");
  if (m.depth() != CV_8U || m.channels() != 1)
    throw std::runtime_error(path + ": labels must be a single-channel 8-bit image");
  return m;
}

void write_png(const std::string& path, const cv::Mat& image) {
  write_atomically(path, [&](const std::string& tmp) {
    // cv::imwrite picks the format from the extension: keep ".png" last.
    const std::string png = tmp + ".png";
    if (!cv::imwrite(png, image, {cv::IMWRITE_PNG_COMPRESSION, 1}))
      throw std::runtime_error(path + ": cannot write the PNG");
    std::filesystem::rename(png, tmp);
  });
}

void write_depth_png(const std::string& path, const cv::Mat& metres, double depth_scale) {
  cv::Mat raw(metres.size(), CV_16U);
  for (int v = 0; v < metres.rows; ++v)
    for (int u = 0; u < metres.cols; ++u) {
      const double d = metres.at<float>(v, u) * depth_scale;
      raw.at<uint16_t>(v, u) =
          (std::isfinite(d) && d > 0 && d < 65535.5) ? uint16_t(std::lround(d)) : 0;
    }
  write_png(path, raw);
}

void expect_size(const cv::Mat& image, int width, int height, const std::string& path) {
  if (image.cols != width || image.rows != height)
    throw std::runtime_error(path + ": image is " + std::to_string(image.cols) + "x" +
                             std::to_string(image.rows) + ", expected " + std::to_string(width) +
                             "x" + std::to_string(height));
}

}  // namespace mvcnet::io
