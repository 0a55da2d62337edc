#include "mvcnet/io/image_io.h"

#include <zlib.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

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

namespace {
void put_be32(std::string& s, uint32_t v) {
  for (int k = 3; k >= 0; --k) s.push_back(char((v >> (8 * k)) & 0xff));
}
uint32_t be32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v = v << 8 | uint8_t(s[at + k]);
  return v;
}
constexpr size_t kPngSignature = 8;
}  // namespace

void write_png_with_text(const std::string& path, const cv::Mat& image, const std::string& keyword,
                         const std::string& text) {
  std::vector<uchar> encoded;
  bool ok = false;
  try {
    ok = cv::imencode(".png", image, encoded, {cv::IMWRITE_PNG_COMPRESSION, 1});
  } catch (const cv::Exception&) {
  }
  if (!ok || encoded.size() < kPngSignature + 12)
    throw std::runtime_error(path + ": cannot encode the PNG");
  std::string bytes(encoded.begin(), encoded.end());
  // The chunk goes just before IEND, the last 12 bytes.
  std::string chunk;
  const std::string data = keyword + std::string(1, '\0') + text;
  put_be32(chunk, uint32_t(data.size()));
  const std::string typed = "tEXt" + data;
  chunk += typed;
  put_be32(chunk,
           uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(typed.data()), uInt(typed.size()))));
  bytes.insert(bytes.size() - 12, chunk);
  write_bytes_atomically(path, bytes);
}

std::string png_text(const std::string& path, const std::string& keyword) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < kPngSignature || bytes.compare(1, 3, "PNG") != 0) return "";
  for (size_t at = kPngSignature; at + 12 <= bytes.size();) {
    const size_t length = be32(bytes, at);
    if (length > bytes.size() - at - 12) return "";
    const std::string type = bytes.substr(at + 4, 4), data = bytes.substr(at + 8, length);
    if (type == "tEXt" && data.compare(0, keyword.size() + 1, keyword + std::string(1, '\0')) == 0)
      return data.substr(keyword.size() + 1);
    if (type == "IEND") return "";
    at += 12 + length;
  }
  return "";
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
