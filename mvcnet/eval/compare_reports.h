#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace mvcnet::eval {

// A score over the runs of one method: mean and sample standard deviation (0 for one
// run); n counts the runs that have it (consistency needs fused views).
struct Statistic {
  double mean = 0, std = 0;
  int n = 0;
};

struct SetSummary {
  Statistic pixel_accuracy, class_accuracy, mean_iou, consistency;
};

// The reports of one method (report.json "method"), in the order first given.
struct MethodSummary {
  std::string method;
  int runs = 0;
  SetSummary single, fused;
};

// Reads mvcnet-eval report.json files and groups them by method. Errors name the file.
std::vector<MethodSummary> summarize_reports(const std::vector<std::string>& report_files);

// One row per method: single-view and fused pixel accuracy / class accuracy / mean IoU /
// consistency side by side, as Markdown; "mean ± std (n runs)" where a method has several
// reports (seeds).
std::string comparison_table(const std::vector<MethodSummary>& methods);
std::string compare_reports(const std::vector<std::string>& report_files);  // both of the above

// The same as JSON: [{method, runs, single: {pixel_accuracy: {mean, std, n}, ...}, fused}].
std::string comparison_json(const std::vector<MethodSummary>& methods);

// Bars of single-view and fused mIoU, pixel accuracy and consistency per method, with
// error bars of one standard deviation.
cv::Mat comparison_chart(const std::vector<MethodSummary>& methods);

// The last line of a table file --compare writes, by which it knows its own file.
inline constexpr const char* kComparisonMark = "<!-- written by mvcnet-eval --compare -->\n";

// Whether `path` is one of --compare's own outputs: a table ending with kComparisonMark,
// a chart whose PNG Software text is "mvcnet-eval --compare", or comparison_json's array.
bool is_comparison_output(const std::string& path);

}  // namespace mvcnet::eval
