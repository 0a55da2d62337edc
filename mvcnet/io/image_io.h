// Reading and writing the project's image files. Every error names the file.
#pragma once

#include <opencv2/core.hpp>

#include <string>

namespace mvcnet::io {

cv::Mat read_color(const std::string& path);  // CV_8UC3 BGR
cv::Mat read_depth(
    const std::string& path,
    double depth_scale);  // CV_32F metres, 0 = missing (16-bit PNG: metres = value / depth_scale)
cv::Mat read_labels(const std::string& path);  // CV_8U

// PNG written atomically (temporary file + rename). 16-bit depth from metres with
// value = round(metres * depth_scale); 0 (missing), NaN and out-of-range give 0.
void write_png(const std::string& path, const cv::Mat& image);
// The same, with a PNG tEXt chunk `keyword`: `text` (e.g. "Software": the writing tool,
// so that it can tell its own earlier output from a user's picture).
void write_png_with_text(const std::string& path, const cv::Mat& image, const std::string& keyword,
                         const std::string& text);
// The text of `path`'s first tEXt chunk named `keyword`; "" when it has none or is no PNG.
std::string png_text(const std::string& path, const std::string& keyword);
void write_depth_png(const std::string& path, const cv::Mat& metres, double depth_scale);

// Throws std::runtime_error naming the file unless image is width x height.
void expect_size(const cv::Mat& image, int width, int height, const std::string& path);

}  // namespace mvcnet::io
