#include "mvcnet/io/plot_curves.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace mvcnet::io {
namespace {

const cv::Scalar kCurveColors[] = {{180, 90, 30},  {40, 130, 240}, {60, 160, 60},  {50, 50, 200},
                                   {160, 80, 150}, {40, 160, 190}, {120, 120, 120}};

std::string tick_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, std::abs(v) >= 1000 || v == std::floor(v) ? "%.0f" : "%.3g", v);
  return b;
}

void curve_text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.4,
                cv::Scalar color = {60, 60, 60}) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat plot_panels(const std::vector<Panel>& panels, const std::string& x_label, int width,
                    int panel_height) {
  const int left = 60, right = 150, top = 24, bottom = 30;
  cv::Mat img(int(panels.size()) * panel_height + 20, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0;
  for (const auto& p : panels)
    for (const auto& c : p.curves)
      for (const auto& [x, y] : c.points)
        if (std::isfinite(y)) x0 = std::min(x0, x), x1 = std::max(x1, x);
  if (!(x1 > x0)) x0 = 0, x1 = std::max(1.0, x1);
  for (size_t pi = 0; pi < panels.size(); ++pi) {
    const auto& p = panels[pi];
    const int oy = int(pi) * panel_height;
    const cv::Rect area(left, oy + top, width - left - right, panel_height - top - bottom);
    double y0 = std::numeric_limits<double>::infinity(), y1 = -y0;
    for (const auto& c : p.curves)
      for (const auto& [x, y] : c.points)
        if (std::isfinite(y)) y0 = std::min(y0, y), y1 = std::max(y1, y);
    if (!std::isfinite(y0)) y0 = 0, y1 = 1;
    if (y1 - y0 < 1e-12) y0 -= 0.5, y1 += 0.5;
    const double pad = 0.05 * (y1 - y0);
    y0 -= pad, y1 += pad;
    cv::rectangle(img, area, cv::Scalar(200, 200, 200), 1);
    for (int k = 0; k <= 4; ++k) {
      const double yv = y0 + (y1 - y0) * k / 4;
      const int yy = area.y + area.height - int(area.height * k / 4.0);
      cv::line(img, {area.x, yy}, {area.x + area.width, yy}, cv::Scalar(235, 235, 235), 1);
      curve_text(img, tick_number(yv), {4, yy + 4}, 0.35);
      const double xv = x0 + (x1 - x0) * k / 4;
      const int xx = area.x + int(area.width * k / 4.0);
      curve_text(img, tick_number(xv), {xx - 10, area.y + area.height + 14}, 0.35);
    }
    curve_text(img, p.title, {area.x, oy + 16}, 0.5, {0, 0, 0});
    for (size_t ci = 0; ci < p.curves.size(); ++ci) {
      const auto& c = p.curves[ci];
      const cv::Scalar color = kCurveColors[ci % (sizeof kCurveColors / sizeof kCurveColors[0])];
      auto to_px = [&](double x, double y) {
        return cv::Point(
            area.x + int(std::lround((x - x0) / (x1 - x0) * area.width)),
            area.y + area.height - int(std::lround((y - y0) / (y1 - y0) * area.height)));
      };
      std::vector<cv::Point> line;
      for (const auto& [x, y] : c.points)
        if (std::isfinite(y)) line.push_back(to_px(x, y));
      if (line.size() == 1) cv::circle(img, line[0], 3, color, cv::FILLED, cv::LINE_AA);
      if (line.size() > 1) cv::polylines(img, line, false, color, 2, cv::LINE_AA);
      const int ly = oy + top + 14 + 16 * int(ci);
      cv::line(img, {width - right + 10, ly - 4}, {width - right + 30, ly - 4}, color, 2);
      curve_text(img, c.name, {width - right + 36, ly}, 0.4);
    }
  }
  curve_text(img, x_label, {width / 2 - 30, img.rows - 4}, 0.4);
  return img;
}

}  // namespace mvcnet::io
