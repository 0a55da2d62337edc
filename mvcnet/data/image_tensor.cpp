#include "mvcnet/data/image_tensor.h"

#include <opencv2/imgproc.hpp>

namespace mvcnet::data {

torch::Tensor rgb_tensor(const cv::Mat& bgr) {
  CV_Assert(bgr.type() == CV_8UC3);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  auto t = torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8);
  return t.permute({2, 0, 1}).to(torch::kFloat).div_(255.0).contiguous();
}

torch::Tensor depth_tensor(const cv::Mat& metres) {
  CV_Assert(metres.type() == CV_32F);
  cv::Mat m = metres.isContinuous() ? metres : metres.clone();
  auto t = torch::from_blob(m.data, {1, m.rows, m.cols}, torch::kFloat).clone();
  return torch::nan_to_num(t, 0.0, 0.0, 0.0);
}

torch::Tensor label_tensor(const cv::Mat& labels) {
  CV_Assert(labels.type() == CV_8U);
  cv::Mat m = labels.isContinuous() ? labels : labels.clone();
  return torch::from_blob(m.data, {m.rows, m.cols}, torch::kUInt8).to(torch::kLong);
}

cv::Mat label_image(const torch::Tensor& labels) {
  auto t = labels.to(torch::kLong).clamp(0, 255).to(torch::kUInt8).contiguous();
  return cv::Mat(int(t.size(0)), int(t.size(1)), CV_8U, t.data_ptr<uint8_t>()).clone();
}

cv::Mat resize_color(const cv::Mat& bgr, int width, int height) {
  if (bgr.cols == width && bgr.rows == height) return bgr;
  cv::Mat out;
  cv::resize(bgr, out, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  return out;
}

cv::Mat resize_nearest(const cv::Mat& image, int width, int height) {
  if (image.cols == width && image.rows == height) return image;
  cv::Mat out;
  cv::resize(image, out, cv::Size(width, height), 0, 0,
             cv::INTER_NEAREST_EXACT);  // pixel-centre aligned, unlike INTER_NEAREST
  return out;
}

}  // namespace mvcnet::data
