// Grouped bar charts with error bars, for people (the study's chart): panels side by
// side, each with one group of bars per category and a legend of the series.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace mvcnet::io {

struct BarPanel {
  std::string title;
  std::vector<std::string> series;      // bar names within a group (legend)
  std::vector<std::string> categories;  // group names (x axis)
  // value[category][series] and its error bar's half length; non-finite values are left
  // out (no bar), a zero or non-finite error draws no bar end.
  std::vector<std::vector<double>> value, error;
};

cv::Mat plot_bars(const std::vector<BarPanel>& panels, int panel_width = 420, int height = 340);

}  // namespace mvcnet::io
