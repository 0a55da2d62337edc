#include "mvcnet/io/palette.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace mvcnet::io {

const std::array<cv::Vec3b, 14>& nyu13_palette_rgb() {
  // The paper's colours (Table III, Fig. 4) by class name: bed FDE728, objects C8E64C, chair
  // 8CD446, furniture 4DC742, ceiling 45D2B0, floor 438CCB, decoration/picture 4262FE,
  // sofa 5240C3, table 7C3FC0, wall D145C1, window FF5454, books FF8000, TV FFA054.
  static const std::array<cv::Vec3b, 14> p{
      cv::Vec3b(0, 0, 0),          cv::Vec3b(0xFD, 0xE7, 0x28), cv::Vec3b(0xFF, 0x80, 0x00),
      cv::Vec3b(0x45, 0xD2, 0xB0), cv::Vec3b(0x8C, 0xD4, 0x46), cv::Vec3b(0x43, 0x8C, 0xCB),
      cv::Vec3b(0x4D, 0xC7, 0x42), cv::Vec3b(0xC8, 0xE6, 0x4C), cv::Vec3b(0x42, 0x62, 0xFE),
      cv::Vec3b(0x52, 0x40, 0xC3), cv::Vec3b(0x7C, 0x3F, 0xC0), cv::Vec3b(0xFF, 0xA0, 0x54),
      cv::Vec3b(0xD1, 0x45, 0xC1), cv::Vec3b(0xFF, 0x54, 0x54)};
  return p;
}

cv::Mat colorize_labels(const cv::Mat& labels) {
  CV_Assert(labels.type() == CV_8U);
  const auto& p = nyu13_palette_rgb();
  cv::Mat out(labels.size(), CV_8UC3);
  for (int v = 0; v < labels.rows; ++v)
    for (int u = 0; u < labels.cols; ++u) {
      const uint8_t l = labels.at<uint8_t>(v, u);
      const cv::Vec3b rgb = l < p.size() ? p[l] : cv::Vec3b(128, 128, 128);
      out.at<cv::Vec3b>(v, u) = cv::Vec3b(rgb[2], rgb[1], rgb[0]);
    }
  return out;
}

cv::Mat error_map(const cv::Mat& predicted, const cv::Mat& truth) {
  CV_Assert(predicted.type() == CV_8U && truth.type() == CV_8U && predicted.size() == truth.size());
  cv::Mat out(truth.size(), CV_8UC3);
  for (int v = 0; v < truth.rows; ++v)
    for (int u = 0; u < truth.cols; ++u) {
      const uint8_t t = truth.at<uint8_t>(v, u);
      out.at<cv::Vec3b>(v, u) = t == 0                             ? cv::Vec3b(0, 0, 0)
                                : predicted.at<uint8_t>(v, u) == t ? cv::Vec3b(150, 170, 150)
                                                                   : cv::Vec3b(40, 40, 230);
    }
  return out;
}

cv::Mat colorize_depth(const cv::Mat& metres, double max_depth) {
  CV_Assert(metres.type() == CV_32F);
  cv::Mat scaled(metres.size(), CV_8U), out;
  for (int v = 0; v < metres.rows; ++v)
    for (int u = 0; u < metres.cols; ++u) {
      const float d = metres.at<float>(v, u);
      scaled.at<uint8_t>(v, u) = std::isfinite(d) && d > 0
                                     ? uint8_t(std::lround(255.0 * std::min(1.0, d / max_depth)))
                                     : 0;
    }
  cv::applyColorMap(scaled, out, cv::COLORMAP_TURBO);
  out.setTo(cv::Scalar(0, 0, 0), scaled == 0);
  return out;
}

}  // namespace mvcnet::io
