// mvcnet-eval --pred DIR --gt DIR|SEQUENCES [--classes nyu13|nyu40|FILE] [--out DIR]
// mvcnet-eval --compare REPORT.json... [--out FILE.md]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>

#include "mvcnet/eval/class_names.h"
#include "mvcnet/eval/compare_reports.h"
#include "mvcnet/eval/evaluation_report.h"
#include "mvcnet/io/atomic_file.h"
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
  app.add_option("--out", o.out, "report folder (default: PRED/eval)");
  app.add_option("--name", o.method, "method name for the report's tables")->capture_default_str();
  app.add_flag("--no-error-maps", no_error_maps, "skip the per-image error maps");
  CLI11_PARSE(app, argc, argv);
  if (!compare.empty()) {
    try {
      for (const auto& report : compare)
        if (!o.out.empty()) mvcnet::io::check_not_input(o.out, "--out", {report, "--compare"});
      const std::string table = mvcnet::eval::compare_reports(compare);
      std::printf("%s", table.c_str());
      if (!o.out.empty()) mvcnet::io::write_text_atomically(o.out, table);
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
    if (std::filesystem::is_regular_file(classes)) inputs.push_back({classes, "--classes"});
    const auto lock = mvcnet::io::claim_output_folder(o.out, "--out", "mvcnet-eval", inputs);
    const auto ev = mvcnet::eval::evaluate_predictions(o);
    mvcnet::eval::write_report(ev, o);
    std::printf("%-28s %10s %10s %8s\n", "", "pixel acc", "class acc", "mIoU");
    for (const auto& s : ev.sets)
      std::printf("%-28s %9.2f%% %9.2f%% %7.2f%%\n", (o.method + " " + s.name).c_str(),
                  100 * s.scores.pixel_accuracy, 100 * s.scores.class_accuracy,
                  100 * s.scores.mean_iou);
    spdlog::info("{} images; report in {}/report.md", ev.images.size(), o.out);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
