// Line plots for people (training curves): panels stacked vertically, each with its
// own y range, a shared x axis label, and a legend.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <utility>
#include <vector>

namespace mvcnet::io {

struct Curve {
  std::string name;
  std::vector<std::pair<double, double>> points;  // (x, y); non-finite y values are skipped
};

struct Panel {
  std::string title;
  std::vector<Curve> curves;
};

cv::Mat plot_panels(const std::vector<Panel>& panels, const std::string& x_label, int width = 900,
                    int panel_height = 260);

}  // namespace mvcnet::io
