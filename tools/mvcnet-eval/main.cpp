// mvcnet-eval --pred DIR --gt DIR|SEQUENCES [--classes nyu13|nyu40|FILE] [--out DIR]
//             [--sequences DIR...] [--occlusion-tol T]
// mvcnet-eval --compare REPORT.json... [--out FILE.md]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "mvcnet/eval/class_names.h"
#include "mvcnet/eval/compare_reports.h"
#include "mvcnet/eval/evaluation_report.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/output_paths.h"

int main(int argc, char** argv) {
  CLI::App app{"Confusion matrix, pixel / class accuracy and IoU of label predictions"};
  mvcnet::eval::EvaluateOptions o;
  std::string classes = "nyu13";
  bool no_error_maps = false;
  app.add_option("--pred", o.pred, "predictions: a folder with single/ and/or fused/ (mvcnet-fuse)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--gt", o.gt, "ground truth: label PNGs of the same names, or sequence files")
      ->check(CLI::ExistingPath);
  std::vector<std::string> compare;
  app.add_option("--compare", compare,
                 "instead: print (and with --out, write) one table of several report.json")
      ->check(CLI::ExistingFile);
  app.add_option("--classes", classes, "nyu13, nyu40 or a file of class names")
      ->capture_default_str();
  app.add_option("--out", o.out, "report folder (default: PRED/eval); with --compare, the table");
  std::string chart, json;
  app.add_option("--chart", chart, "with --compare: a bar chart of the table (PNG)");
  app.add_option("--json", json, "with --compare: the table's numbers as JSON");
  app.add_option("--name", o.method, "method name for the report's tables")->capture_default_str();
  app.add_flag("--no-error-maps", no_error_maps, "skip the per-image error maps");
  app.add_option("--sequences", o.sequences,
                 "consistency: the fused sequences (default: those PRED/summary.json names)")
      ->check(CLI::ExistingPath);
  app.add_option("--occlusion-tol", o.occlusion_tol,
                 "consistency: relative depth difference of the occlusion test")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  for (const unsigned char c : o.method)
    if (c < 0x20 || c == 0x7f || c == '|') {
      spdlog::error(
          "--name '{}': a control character or '|' (the name is a cell of report.md's "
          "tables)",
          o.method);
      return 2;
    }
  if (!std::isfinite(o.occlusion_tol)) {
    spdlog::error("--occlusion-tol must be a finite number in [0, 10]");
    return 2;
  }
  if (compare.empty() && (!chart.empty() || !json.empty())) {
    spdlog::error("--chart and --json are outputs of --compare, which is not given");
    return 2;
  }
  if (!compare.empty()) {
    if (!o.pred.empty() || !o.gt.empty()) {
      spdlog::error("--compare summarises reports: --pred and --gt are for evaluating one");
      return 2;
    }
    try {
      // The three outputs: new files, or this tool's own earlier ones (recognised by their
      // content), never a user's file or one of the reports.
      std::vector<mvcnet::io::InputPath> inputs;
      for (const auto& report : compare) inputs.push_back({report, "--compare"});
      using mvcnet::eval::is_comparison_output;
      const std::vector<std::pair<std::string, std::string>> outputs{
          {o.out, "--out"}, {chart, "--chart"}, {json, "--json"}};
      for (size_t i = 0; i < outputs.size(); ++i) {
        if (outputs[i].first.empty()) continue;
        for (size_t j = 0; j < i; ++j) {
          std::error_code ec;
          if (!outputs[j].first.empty() &&
              std::filesystem::weakly_canonical(std::filesystem::absolute(outputs[i].first), ec) ==
                  std::filesystem::weakly_canonical(std::filesystem::absolute(outputs[j].first), ec))
            throw std::runtime_error(outputs[i].second + " and " + outputs[j].second +
                                     " are one file (" + outputs[i].first +
                                     "): one output would replace the other");
        }
        mvcnet::io::check_output_file(outputs[i].first, outputs[i].second, inputs,
                                      is_comparison_output);
      }
      const auto methods = mvcnet::eval::summarize_reports(compare);
      const std::string table = mvcnet::eval::comparison_table(methods);
      std::printf("%s", table.c_str());
      if (!o.out.empty())
        mvcnet::io::write_text_atomically(o.out, table + mvcnet::eval::kComparisonMark);
      if (!chart.empty())
        mvcnet::io::write_png_with_text(chart, mvcnet::eval::comparison_chart(methods), "Software",
                                        "mvcnet-eval --compare");
      if (!json.empty())
        mvcnet::io::write_text_atomically(json, mvcnet::eval::comparison_json(methods));
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 1;
    }
    return 0;
  }
  if (o.pred.empty() || o.gt.empty()) {
    spdlog::error("--pred and --gt are required (or --compare REPORT...)");
    return 2;
  }
  if (o.out.empty()) o.out = (std::filesystem::path(o.pred) / "eval").string();
  o.error_maps = !no_error_maps;
  try {
    o.class_names = mvcnet::eval::class_names_from(classes);
    std::vector<mvcnet::io::InputPath> inputs{{o.pred, "--pred", /*output_may_be_inside=*/true},
                                              {o.gt, "--gt"}};
    for (const auto& s : o.sequences) inputs.push_back({s, "--sequences"});
    if (std::filesystem::is_regular_file(classes)) inputs.push_back({classes, "--classes"});
    const auto lock = mvcnet::io::claim_output_folder(o.out, "--out", "mvcnet-eval", inputs);
    const auto ev = mvcnet::eval::evaluate_predictions(o);
    mvcnet::eval::write_report(ev, o);
    std::printf("%-28s %10s %10s %8s %12s\n", "", "pixel acc", "class acc", "mIoU", "consistency");
    for (const auto& s : ev.sets) {
      std::string c = "-";
      if (ev.consistency && (s.name == "single" || s.name == "fused")) {
        char b[16];
        std::snprintf(b, sizeof b, "%.2f%%",
                      100 * (s.name == "single" ? ev.consistency->single : ev.consistency->fused));
        c = b;
      }
      std::printf("%-28s %9.2f%% %9.2f%% %7.2f%% %12s\n", (o.method + " " + s.name).c_str(),
                  100 * s.scores.pixel_accuracy, 100 * s.scores.class_accuracy,
                  100 * s.scores.mean_iou, c.c_str());
    }
    spdlog::info("{} images; report in {}/report.md", ev.images.size(), o.out);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
