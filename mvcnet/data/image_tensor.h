// OpenCV images <-> the tensors the network takes (docs/conventions.md), with the
// resizing rules of the data pipeline: colour bicubic, depth and labels nearest.
#pragma once

#include <torch/torch.h>
#include <opencv2/core.hpp>

namespace mvcnet::data {

torch::Tensor rgb_tensor(const cv::Mat& bgr);       // CV_8UC3 BGR -> [3,H,W] float RGB in [0,1]
torch::Tensor depth_tensor(const cv::Mat& metres);  // CV_32F -> [1,H,W] float metres (NaN -> 0)
torch::Tensor label_tensor(const cv::Mat& labels);  // CV_8U -> [H,W] int64
cv::Mat label_image(
    const torch::Tensor& labels);  // [H,W] integer -> CV_8U (values clamped to 0..255)

cv::Mat resize_color(const cv::Mat& bgr, int width, int height);      // bicubic
cv::Mat resize_nearest(const cv::Mat& image, int width, int height);  // depth, labels

}  // namespace mvcnet::data
