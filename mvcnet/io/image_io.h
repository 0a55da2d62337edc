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
void write_depth_png(const std::string& path, const cv::Mat& metres, double depth_scale);

// Throws std::runtime_error naming the file unless image is width x height.
void expect_size(const cv::Mat& image, int width, int height, const std::string& path);

}  // namespace mvcnet::io
