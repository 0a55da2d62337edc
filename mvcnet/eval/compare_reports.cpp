#include "mvcnet/eval/compare_reports.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <stdexcept>

namespace mvcnet::eval {
namespace {

std::string cell(const YAML::Node& set) {
  if (!set) return "- | - | -";
  char b[64];
  std::snprintf(b, sizeof b, "%.2f | %.2f | %.2f", 100 * set["pixel_accuracy"].as<double>(),
                100 * set["class_accuracy"].as<double>(), 100 * set["mean_iou"].as<double>());
  return b;
}

}  // namespace

std::string compare_reports(const std::vector<std::string>& files) {
  std::string md =
      "| model | single view: pixel acc | class acc | mIoU | fused: pixel acc | class acc | "
      "mIoU |\n|---|---|---|---|---|---|---|\n";
  for (const auto& f : files) {
    YAML::Node r;
    try {
      r = YAML::LoadFile(f);  // JSON is YAML
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(f + ": not a readable report (" + e.what() + ")");
    }
    const YAML::Node& c = r;
    if (!c["sets"] || !c["method"]) throw std::runtime_error(f + ": not an mvcnet-eval report");
    md += "| " + c["method"].as<std::string>() + " | " + cell(c["sets"]["single"]) + " | " +
          cell(c["sets"]["fused"]) + " |\n";
  }
  return md;
}

}  // namespace mvcnet::eval
