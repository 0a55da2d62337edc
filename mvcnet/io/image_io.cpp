#include "mvcnet/io/image_io.h"

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"

namespace mvcnet::io {
namespace {

// Read as stored (no conversion), so the checks below see the file's real channels and
// bit depth: IMREAD_COLOR would turn grey or 16-bit colour into 8-bit BGR, and
// IMREAD_ANYDEPTH a 3-channel 16-bit image into grey, without a word.
cv::Mat read(const std::string& path, const char* what) {
  if (!std::filesystem::is_regular_file(path))
    throw std::runtime_error(path + ": " + what + " file does not exist");
  cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (m.empty())
    throw std::runtime_error(path + ": cannot decode the " + std::string(what) +
                             " image (corrupt or not an image)");
  return m;
}

std::string type_text(const cv::Mat& m) {
  const int bits = m.depth() == CV_8U || m.depth() == CV_8S     ? 8
                   : m.depth() == CV_16U || m.depth() == CV_16S ? 16
                   : m.depth() == CV_64F                        ? 64
                                                                : 32;
  return std::to_string(m.channels()) + " channel(s) of " + std::to_string(bits) + " bits";
}

void expect_type(const cv::Mat& m, int depth, int channels, const std::string& path,
                 const std::string& what) {
  if (m.depth() != depth || m.channels() != channels)
    throw std::runtime_error(path + ": " + what + ", got " + type_text(m));
}

}  // namespace

cv::Mat read_color(const std::string& path) {
  cv::Mat m = read(path, "colour");
  expect_type(m, CV_8U, 3, path, "colour must be an 8-bit image with 3 channels");
  return m;
}

cv::Mat read_depth(const std::string& path, double depth_scale) {
  cv::Mat raw = read(path, "depth");
  expect_type(raw, CV_16U, 1, path, "depth must be a single-channel 16-bit image");
  cv::Mat metres;
  raw.convertTo(metres, CV_32F, 1.0 / depth_scale);
  return metres;
}

cv::Mat read_labels(const std::string& path) {
  cv::Mat m = read(path, "label");
  expect_type(m, CV_8U, 1, path, "labels must be a single-channel 8-bit image");
  return m;
}

void write_png(const std::string& path, const cv::Mat& image) {
  write_atomically(path, [&](const std::string& tmp) {
    // cv::imwrite picks the format from the extension: keep ".png" last.
    const std::string png = tmp + ".png";
    bool written = false;
    try {
      written = cv::imwrite(png, image, {cv::IMWRITE_PNG_COMPRESSION, 1});
    } catch (const cv::Exception&) {
    }
    std::error_code ec;
    if (written) std::filesystem::rename(png, tmp, ec);
    if (!written || ec) {
      std::filesystem::remove(png, ec);
      throw std::runtime_error(path + ": cannot write the PNG (disk full or not writable?)");
    }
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
