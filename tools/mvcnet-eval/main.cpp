// Scores of label predictions, and tables comparing several reports (docs/tools.md,
// "mvcnet-eval").
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "mvcnet/eval/class_names.h"
#include "mvcnet/eval/compare_reports.h"
#include "mvcnet/eval/evaluation_report.h"
#include "mvcnet/eval/vertex_labels.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/output_paths.h"
#include "mvcnet/io/provenance.h"
#include "tool_cli.h"

int main(int argc, char** argv) {
  mvcnet::cli::Tool tool("mvcnet-eval",
                         "Confusion matrix, pixel / class accuracy and IoU of label predictions");
  auto& app = tool.app();
  mvcnet::eval::EvaluateOptions o;
  std::string classes = "nyu13";
  bool no_error_maps = false;
  app.add_option("--pred", o.pred, "predictions: a folder with single/ and/or fused/ (mvcnet-fuse)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--gt", o.gt, "ground truth: label PNGs of the same names, or sequence files")
      ->check(CLI::ExistingPath);
  std::vector<std::string> compare;
  app.add_option("--compare", compare,
                 "instead: print one table of several report.json (with --out: OUT/comparison.md, "
                 ".png, .json)")
      ->check(CLI::ExistingFile);
  std::string vertex_pred, vertex_gt;
  app.add_option("--vertex-pred", vertex_pred,
                 "instead: a folder of <scene>.txt per-vertex labels (one class id per line, in "
                 "the mesh's vertex order), scored by the ScanNet 3D benchmark's rules")
      ->check(CLI::ExistingDirectory);
  app.add_option("--vertex-gt", vertex_gt, "with --vertex-pred: the true <scene>.txt labels")
      ->check(CLI::ExistingDirectory);
  app.add_option("--classes", classes, "nyu13, nyu40 or a file of class names")
      ->capture_default_str();
  app.add_option("--out", o.out, "output folder (default: PRED/eval; with --compare: none)");
  app.add_option("--name", o.method, "method name for the report's tables")->capture_default_str();
  app.add_flag("--no-error-maps", no_error_maps, "skip the per-image error maps");
  app.add_option("--sequences", o.sequences,
                 "consistency: the fused sequences (default: those PRED/summary.json names)")
      ->check(CLI::ExistingPath);
  app.add_option("--occlusion-tol", o.occlusion_tol,
                 "consistency: relative depth difference of the occlusion test")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  tool.add_threads();
  tool.add_no_progress();
  if (const auto code = tool.parse(argc, argv)) return *code;
  tool.apply_threads();
  return tool.run([&] {
    using mvcnet::cli::UsageError;
    namespace fs = std::filesystem;
    for (const unsigned char c : o.method)
      if (c < 0x20 || c == 0x7f || c == '|')
        throw UsageError("--name '" + o.method +
                         "': a control character or '|' (the name is a cell of report.md's "
                         "tables)");
    if (!std::isfinite(o.occlusion_tol))
      throw UsageError("--occlusion-tol must be a finite number in [0, 10]");
    if (!vertex_pred.empty() || !vertex_gt.empty()) {
      if (vertex_pred.empty() || vertex_gt.empty())
        throw UsageError("--vertex-pred and --vertex-gt go together");
      if (!o.pred.empty() || !o.gt.empty() || !compare.empty())
        throw UsageError(
            "--vertex-pred scores per-vertex labels: --pred, --gt and --compare are "
            "other modes");
      const auto names = mvcnet::eval::class_names_from(classes);
      const auto s =
          mvcnet::eval::score_vertex_label_folders(vertex_pred, vertex_gt, int64_t(names.size()));
      const std::string table = mvcnet::eval::vertex_scores_table(s, names);
      std::printf("%s", table.c_str());
      if (!o.out.empty()) {
        const auto lock = mvcnet::io::claim_output_folder(
            o.out, "--out", "mvcnet-eval --vertex-pred",
            {{vertex_pred, "--vertex-pred"}, {vertex_gt, "--vertex-gt"}});
        const fs::path out(o.out);
        mvcnet::io::write_text_atomically((out / "report.md").string(), table);
        auto json = mvcnet::eval::vertex_scores_json(s, names);
        json.set("provenance", mvcnet::io::provenance_json());
        mvcnet::io::write_text_atomically((out / "report.json").string(), json.dump(2) + "\n");
      }
      return 0;
    }
    if (!compare.empty()) {
      if (!o.pred.empty() || !o.gt.empty())
        throw UsageError("--compare summarises reports: --pred and --gt are for evaluating one");
      const auto methods = mvcnet::eval::summarize_reports(compare);
      const std::string table = mvcnet::eval::comparison_table(methods);
      std::printf("%s", table.c_str());
      if (!o.out.empty()) {
        std::vector<mvcnet::io::InputPath> inputs;
        for (const auto& report : compare) inputs.push_back({report, "--compare"});
        const auto lock =
            mvcnet::io::claim_output_folder(o.out, "--out", "mvcnet-eval --compare", inputs);
        const fs::path out(o.out);
        mvcnet::io::write_text_atomically((out / "comparison.md").string(),
                                          table + mvcnet::eval::kComparisonMark);
        mvcnet::io::write_png_with_text((out / "comparison.png").string(),
                                        mvcnet::eval::comparison_chart(methods), "Software",
                                        "mvcnet-eval --compare");
        mvcnet::io::write_text_atomically(
            (out / "comparison.json").string(),
            "{\"provenance\": " + mvcnet::io::provenance_json().dump() +
                ",\n\"methods\": " + mvcnet::eval::comparison_json(methods) + "}\n");
        spdlog::info("{} reports; table, chart and numbers in {}/comparison.{{md,png,json}}",
                     compare.size(), o.out);
      }
      return 0;
    }
    if (o.pred.empty() || o.gt.empty())
      throw UsageError("--pred and --gt are required (or --compare REPORT...)");
    if (o.out.empty()) o.out = (fs::path(o.pred) / "eval").string();
    o.error_maps = !no_error_maps;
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
    return 0;
  });
}
