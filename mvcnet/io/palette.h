// Pictures for people: labels in the paper's colours, error maps, depth colour maps.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>

namespace mvcnet::io {

// The paper's 13-class palette (Table III), indexed by the project's label order
// (1 bed, 2 books, 3 ceiling, 4 chair, 5 floor, 6 furniture, 7 objects, 8 picture,
// 9 sofa, 10 table, 11 tv, 12 wall, 13 window); 0 = void = black. RGB.
const std::array<cv::Vec3b, 14>& nyu13_palette_rgb();

cv::Mat colorize_labels(const cv::Mat& labels);  // CV_8U -> CV_8UC3 BGR; labels > 13 grey
// Correct pixels green-grey, wrong red, void (gt 0) black.
cv::Mat error_map(const cv::Mat& predicted, const cv::Mat& truth);
// Metres -> BGR turbo-like colour map over [0, max_depth]; missing depth black.
cv::Mat colorize_depth(const cv::Mat& metres, double max_depth);

}  // namespace mvcnet::io
