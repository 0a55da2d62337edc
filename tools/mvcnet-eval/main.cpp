// mvcnet-eval --pred DIR --gt DIR|SEQUENCES [--classes nyu13|nyu40|FILE] [--out DIR]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>

#include "mvcnet/eval/class_names.h"
#include "mvcnet/eval/evaluation_report.h"

int main(int argc, char** argv) {
  CLI::App app{"Confusion matrix, pixel / class accuracy and IoU of label predictions"};
  mvcnet::eval::EvaluateOptions o;
  std::string classes = "nyu13";
  bool no_error_maps = false;
  app.add_option("--pred", o.pred, "predictions: a folder with single/ and/or fused/ (mvcnet-fuse)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--gt", o.gt, "ground truth: label PNGs of the same names, or sequence files")
      ->required()
      ->check(CLI::ExistingPath);
  app.add_option("--classes", classes, "nyu13, nyu40 or a file of class names")
      ->capture_default_str();
  app.add_option("--out", o.out, "report folder (default: PRED/eval)");
  app.add_option("--name", o.method, "method name for the report's tables")->capture_default_str();
  app.add_flag("--no-error-maps", no_error_maps, "skip the per-image error maps");
  CLI11_PARSE(app, argc, argv);
  if (o.out.empty()) o.out = (std::filesystem::path(o.pred) / "eval").string();
  o.error_maps = !no_error_maps;
  try {
    o.class_names = mvcnet::eval::class_names_from(classes);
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
