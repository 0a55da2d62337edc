// NYU Depth v2 class mappings (894 -> 40 -> 13) and the official split, from the
// tables in third_party/nyu compiled into the library.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace mvcnet::data::nyu {

enum class ClassSet { k13, k40 };

// Lookup table over raw labels 0..894 (0 = unlabeled -> 0 = void). Remapping goes
// through the table in one pass, never class by class in place (a known bug of the
// latter maps some classes twice).
const std::vector<uint8_t>& label_map(ClassSet set);
const std::vector<std::string>& class_names(ClassSet set);      // K names for labels 1..K
cv::Mat remap_labels(const cv::Mat& raw_labels, ClassSet set);  // CV_16U/CV_8U -> CV_8U

// 0-based indices of the 795 training and 654 test frames of the labeled set.
const std::vector<int>& train_indices();
const std::vector<int>& test_indices();

ClassSet class_set_from_string(const std::string& s);  // "nyu13" or "nyu40"

}  // namespace mvcnet::data::nyu
