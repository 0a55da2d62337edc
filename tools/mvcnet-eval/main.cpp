// mvcnet-eval --pred DIR --gt DIR|SEQUENCES [--classes nyu13|nyu40|FILE] [--out DIR]
//             [--sequences DIR...] [--occlusion-tol T]
// mvcnet-eval --compare REPORT.json... [--out FILE.md]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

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
  if (!compare.empty()) {
    try {
      for (const auto& report : compare) {
        if (!o.out.empty()) mvcnet::io::check_not_input(o.out, "--out", {report, "--compare"});
        if (!chart.empty()) mvcnet::io::check_not_input(chart, "--chart", {report, "--compare"});
        if (!json.empty()) mvcnet::io::check_not_input(json, "--json", {report, "--compare"});
      }
      const auto methods = mvcnet::eval::summarize_reports(compare);
      const std::string table = mvcnet::eval::comparison_table(methods);
      std::printf("%s", table.c_str());
      if (!o.out.empty()) mvcnet::io::write_text_atomically(o.out, table);
      if (!chart.empty()) mvcnet::io::write_png(chart, mvcnet::eval::comparison_chart(methods));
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
