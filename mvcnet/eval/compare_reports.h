#pragma once

#include <string>
#include <vector>

namespace mvcnet::eval {

// The demo's final table: one row per report.json (mvcnet-eval), single-view and fused
// pixel accuracy / class accuracy / mean IoU side by side, as Markdown. Errors name the
// file.
std::string compare_reports(const std::vector<std::string>& report_files);

}  // namespace mvcnet::eval
