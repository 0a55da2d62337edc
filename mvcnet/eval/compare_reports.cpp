#include "mvcnet/eval/compare_reports.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <stdexcept>

#include "mvcnet/config/yaml_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/plot_bars.h"

namespace mvcnet::eval {
namespace {

// Adds a run's value: mean and the sum of squared deviations (Welford), std at the end.
struct Accumulator {
  double mean = 0, m2 = 0;
  int n = 0;
  void add(double v) {
    ++n;
    const double d = v - mean;
    mean += d / n;
    m2 += d * (v - mean);
  }
  Statistic statistic() const { return {mean, n > 1 ? std::sqrt(m2 / (n - 1)) : 0.0, n}; }
};

struct SetAccumulator {
  Accumulator pixel, cls, iou, consistency;
  void add(const YAML::Node& set, const std::string& file) {
    auto score = [&](const char* key) {
      const double v = set[key].as<double>();
      if (!(v >= 0 && v <= 1))
        throw std::runtime_error(file + ": score '" + key + "' is " + std::to_string(v) +
                                 ", not a share in [0, 1]");
      return v;
    };
    try {
      pixel.add(score("pixel_accuracy"));
      cls.add(score("class_accuracy"));
      iou.add(score("mean_iou"));
      if (set["consistency"]) consistency.add(score("consistency"));
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(file + ": a prediction set without its scores (" + e.what() + ")");
    }
  }
  SetSummary summary() const {
    return {pixel.statistic(), cls.statistic(), iou.statistic(), consistency.statistic()};
  }
};

std::string percent(const Statistic& s, bool several) {
  if (s.n == 0) return "-";
  char b[48];
  if (several)
    std::snprintf(b, sizeof b, "%.2f ± %.2f", 100 * s.mean, 100 * s.std);
  else
    std::snprintf(b, sizeof b, "%.2f", 100 * s.mean);
  return b;
}

std::string cells(const SetSummary& s, int runs) {
  if (s.mean_iou.n == 0) return "- | - | - | -";
  // A score some runs lack (consistency needs fused views) says over how many it is.
  auto p = [runs](const Statistic& x) {
    return percent(x, x.n > 1) + (x.n > 0 && x.n != runs ? " (n=" + std::to_string(x.n) + ")" : "");
  };
  return p(s.pixel_accuracy) + " | " + p(s.class_accuracy) + " | " + p(s.mean_iou) + " | " +
         p(s.consistency);
}

}  // namespace

std::vector<MethodSummary> summarize_reports(const std::vector<std::string>& files) {
  std::vector<std::string> order;
  std::map<std::string, std::pair<SetAccumulator, SetAccumulator>> acc;
  std::map<std::string, int> runs;
  std::vector<std::string> classes;  // every report's, the first's
  std::string classes_file;
  std::map<std::string, std::string> given;  // canonical path -> as given
  for (const auto& f : files) {
    std::error_code ec;
    const auto canonical = std::filesystem::weakly_canonical(f, ec).string();
    if (const auto [at, fresh] = given.emplace(canonical, f); !fresh)
      throw std::runtime_error(f + ": is given twice (also as " + at->second +
                               "): a run counts once");
    YAML::Node r;
    try {
      r = config::load_yaml_file(f);  // JSON is YAML
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(f + ": not a readable report (" + e.what() + ")");
    }
    if (!r.IsMap() || !r["sets"] || !r["method"])
      throw std::runtime_error(f + ": not an mvcnet-eval report");
    std::vector<std::string> these;
    try {
      these = r["classes"].as<std::vector<std::string>>();
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(f + ": 'classes' must list the class names (" + e.what() + ")");
    }
    if (classes_file.empty()) {
      classes = these;
      classes_file = f;
    } else if (these != classes) {
      throw std::runtime_error(f + ": its " + std::to_string(these.size()) +
                               " classes are not those of " + classes_file + " (" +
                               std::to_string(classes.size()) +
                               "): scores over different class sets are not comparable");
    }
    const auto method = r["method"].as<std::string>();
    if (!runs.count(method)) order.push_back(method);
    ++runs[method];
    if (r["sets"]["single"]) acc[method].first.add(r["sets"]["single"], f);
    if (r["sets"]["fused"]) acc[method].second.add(r["sets"]["fused"], f);
  }
  std::vector<MethodSummary> out;
  for (const auto& m : order)
    out.push_back({m, runs[m], acc[m].first.summary(), acc[m].second.summary()});
  return out;
}

std::string comparison_table(const std::vector<MethodSummary>& methods) {
  bool several = false;
  for (const auto& m : methods) several = several || m.runs > 1;
  std::string md = std::string("| model |") + (several ? " runs |" : "") +
                   " single view: pixel acc | class acc | mIoU | consistency | fused: pixel acc | "
                   "class acc | mIoU | consistency |\n|---|" +
                   (several ? "---|" : "") + "---|---|---|---|---|---|---|---|\n";
  for (const auto& m : methods)
    md += "| " + m.method + " | " + (several ? std::to_string(m.runs) + " | " : "") +
          cells(m.single, m.runs) + " | " + cells(m.fused, m.runs) + " |\n";
  if (several) md += "\nmean ± sample standard deviation over the runs of each model (%).\n";
  return md;
}

std::string compare_reports(const std::vector<std::string>& files) {
  return comparison_table(summarize_reports(files));
}

std::string comparison_json(const std::vector<MethodSummary>& methods) {
  auto stat = [](const Statistic& s) {
    return io::Json::object().set("mean", s.mean).set("std", s.std).set("n", s.n);
  };
  auto set = [&](const SetSummary& s) {
    return io::Json::object()
        .set("pixel_accuracy", stat(s.pixel_accuracy))
        .set("class_accuracy", stat(s.class_accuracy))
        .set("mean_iou", stat(s.mean_iou))
        .set("consistency", stat(s.consistency));
  };
  io::Json all = io::Json::array();
  for (const auto& m : methods)
    all.push(io::Json::object()
                 .set("method", m.method)
                 .set("runs", m.runs)
                 .set("single", set(m.single))
                 .set("fused", set(m.fused)));
  return all.dump(2) + "\n";
}

cv::Mat comparison_chart(const std::vector<MethodSummary>& methods) {
  std::vector<io::BarPanel> panels;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto panel = [&](const std::string& title, Statistic SetSummary::*score) {
    io::BarPanel p;
    p.title = title;
    p.series = {"single view", "fused"};
    for (const auto& m : methods) {
      p.categories.push_back(m.method);
      std::vector<double> v, e;
      for (const SetSummary* s : {&m.single, &m.fused}) {
        const Statistic& st = s->*score;
        v.push_back(st.n ? 100 * st.mean : nan);
        e.push_back(st.n > 1 ? 100 * st.std : 0.0);
      }
      p.value.push_back(v);
      p.error.push_back(e);
    }
    panels.push_back(p);
  };
  panel("mean IoU (%)", &SetSummary::mean_iou);
  panel("pixel accuracy (%)", &SetSummary::pixel_accuracy);
  panel("multi-view consistency (%)", &SetSummary::consistency);
  return io::plot_bars(panels, std::max(360, 90 * int(methods.size()) + 60));
}

bool is_comparison_output(const std::string& path) {
  if (io::png_text(path, "Software") == "mvcnet-eval --compare") return true;
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string mark = kComparisonMark;
  if (text.size() >= mark.size() && text.compare(text.size() - mark.size(), mark.size(), mark) == 0)
    return true;
  try {
    const auto doc = config::load_yaml_text(text, path);
    if (!doc.IsSequence() || doc.size() == 0) return false;
    for (const auto& m : doc)
      if (!m.IsMap() || m.size() != 4 || !m["method"] || !m["runs"] || !m["single"] || !m["fused"])
        return false;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace mvcnet::eval
