#include "mvcnet/io/plot_bars.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace mvcnet::io {
namespace {

const cv::Scalar kBarColors[] = {{180, 130, 70}, {40, 130, 240}, {60, 160, 60}, {50, 50, 200}};

void bar_text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.38,
              cv::Scalar color = {60, 60, 60}) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat plot_bars(const std::vector<BarPanel>& panels, int panel_width, int height) {
  const int left = 44, right = 12, top = 42, bottom = 64;
  cv::Mat img(height, std::max(1, int(panels.size())) * panel_width, CV_8UC3,
              cv::Scalar(255, 255, 255));
  for (size_t pi = 0; pi < panels.size(); ++pi) {
    const auto& p = panels[pi];
    const int ox = int(pi) * panel_width;
    const cv::Rect area(ox + left, top, panel_width - left - right, height - top - bottom);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (size_t c = 0; c < p.value.size(); ++c)
      for (size_t s = 0; s < p.value[c].size(); ++s) {
        const double v = p.value[c][s];
        if (!std::isfinite(v)) continue;
        const double e = s < p.error[c].size() && std::isfinite(p.error[c][s]) ? p.error[c][s] : 0;
        lo = std::min(lo, v - e), hi = std::max(hi, v + e);
      }
    if (!std::isfinite(lo)) lo = 0, hi = 1;
    // Bars start at a round value below the smallest: differences of a few points stay
    // visible (the axis says where it starts).
    const double span = std::max(hi - lo, 1e-9);
    const double step = std::pow(10.0, std::floor(std::log10(span)));
    const double y0 = std::max(0.0, std::floor((lo - 0.5 * span) / step) * step);
    const double y1 = std::ceil((hi + 0.1 * span) / step) * step;
    auto to_y = [&](double v) {
      return area.y + area.height - int(std::lround((v - y0) / (y1 - y0) * area.height));
    };
    cv::rectangle(img, area, cv::Scalar(200, 200, 200), 1);
    for (int k = 0; k <= 4; ++k) {
      const double v = y0 + (y1 - y0) * k / 4;
      const int y = to_y(v);
      cv::line(img, {area.x, y}, {area.x + area.width, y}, cv::Scalar(235, 235, 235), 1);
      char b[32];
      std::snprintf(b, sizeof b, "%.1f", v);
      bar_text(img, b, {ox + 4, y + 4}, 0.33);
    }
    bar_text(img, p.title, {area.x, 16}, 0.45, {0, 0, 0});
    for (size_t s = 0; s < p.series.size(); ++s) {
      const cv::Scalar color = kBarColors[s % (sizeof kBarColors / sizeof kBarColors[0])];
      const int lx = area.x + 4 + int(s) * 110;
      cv::rectangle(img, cv::Rect(lx, 24, 10, 10), color, cv::FILLED);
      bar_text(img, p.series[s], {lx + 14, 33}, 0.35);
    }
    const int groups = std::max<int>(1, int(p.categories.size()));
    const double group_w = double(area.width) / groups;
    const int n_series = std::max<int>(1, int(p.series.size()));
    const double bar_w = 0.8 * group_w / n_series;
    for (size_t c = 0; c < p.categories.size(); ++c) {
      const double gx = area.x + c * group_w + 0.1 * group_w;
      for (size_t s = 0; s < p.series.size() && c < p.value.size() && s < p.value[c].size(); ++s) {
        const double v = p.value[c][s];
        if (!std::isfinite(v)) continue;
        const int x0 = int(std::lround(gx + s * bar_w)),
                  x1 = int(std::lround(gx + (s + 1) * bar_w)) - 2;
        const cv::Scalar color = kBarColors[s % (sizeof kBarColors / sizeof kBarColors[0])];
        cv::rectangle(img, cv::Point(x0, to_y(std::max(v, y0))), cv::Point(x1, to_y(y0)), color,
                      cv::FILLED);
        const double e = s < p.error[c].size() ? p.error[c][s] : 0;
        if (std::isfinite(e) && e > 0) {
          const int xm = (x0 + x1) / 2;
          cv::line(img, {xm, to_y(v - e)}, {xm, to_y(v + e)}, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
          cv::line(img, {xm - 3, to_y(v - e)}, {xm + 3, to_y(v - e)}, cv::Scalar(0, 0, 0), 1);
          cv::line(img, {xm - 3, to_y(v + e)}, {xm + 3, to_y(v + e)}, cv::Scalar(0, 0, 0), 1);
        }
      }
      // Category names under the group, in two lines where long ("MVCNet-MaxPool").
      const std::string& name = p.categories[c];
      const auto dash = name.find('-');
      const int tx = int(std::lround(gx));
      if (dash != std::string::npos && name.size() > 10) {
        bar_text(img, name.substr(0, dash + 1), {tx, area.y + area.height + 16}, 0.33);
        bar_text(img, name.substr(dash + 1), {tx, area.y + area.height + 30}, 0.33);
      } else {
        bar_text(img, name, {tx, area.y + area.height + 16}, 0.33);
      }
    }
  }
  return img;
}

}  // namespace mvcnet::io
