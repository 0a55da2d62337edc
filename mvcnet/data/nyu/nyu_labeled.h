// The NYU Depth v2 labeled set, nyu_depth_v2_labeled.mat: MATLAB v7.3, i.e. HDF5, with
// MATLAB's column-major arrays stored transposed: images [N][3][W][H] uint8, depths
// [N][W][H] metres, labels [N][W][H] uint16 (0 = unlabeled, 1..894), and the cell
// arrays rawRgbFilenames, rawDepthFilenames, scenes as [1][N] object references to
// uint16 character arrays.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>

namespace mvcnet::data::nyu {

struct LabeledFrame {
  cv::Mat rgb;               // CV_8UC3 BGR, H x W
  cv::Mat depth;             // CV_32F metres (the dataset's in-painted "depths")
  cv::Mat depth_with_holes;  // CV_32F metres with the sensor's holes ("rawDepths"), empty if absent
  cv::Mat labels;            // CV_16U, raw class ids 0..894
  std::string raw_rgb, raw_depth, scene;  // e.g. "bedroom_0001", "bedroom_0001/r-...ppm"
};

class LabeledFile {
 public:
  explicit LabeledFile(const std::string& path);  // errors name the file and the dataset
  ~LabeledFile();
  LabeledFile(const LabeledFile&) = delete;
  LabeledFile& operator=(const LabeledFile&) = delete;

  int64_t size() const { return count_; }
  int width() const { return width_; }
  int height() const { return height_; }
  LabeledFrame frame(int64_t i) const;  // 0-based

 private:
  std::string read_string_cell(const char* dataset, int64_t i) const;
  std::string path_;
  int64_t file_ = -1;  // hid_t
  int64_t count_ = 0;
  int width_ = 0, height_ = 0;
};

}  // namespace mvcnet::data::nyu
