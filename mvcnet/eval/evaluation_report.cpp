#include "mvcnet/eval/evaluation_report.h"

#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/provenance.h"

namespace mvcnet::eval {
namespace {

namespace fs = std::filesystem;

std::string pct(double v) {
  char b[16];
  std::snprintf(b, sizeof b, "%.2f", 100 * v);
  return b;
}

std::string set_label(const std::string& set, const std::string& method) {
  if (set == "single") return method + " (single view)";
  if (set == "fused") return method + " (fused)";
  return method;
}

}  // namespace

io::Json scores_json(const SegmentationScores& s, const std::vector<std::string>& names) {
  io::Json per_iou = io::Json::object(), per_acc = io::Json::object(), freq = io::Json::object();
  for (size_t c = 0; c < names.size(); ++c) {
    per_iou.set(names[c], s.ious[c]);
    per_acc.set(names[c], s.class_accuracies[c]);
    freq.set(names[c], s.frequency[c]);
  }
  return io::Json::object()
      .set("pixel_accuracy", s.pixel_accuracy)
      .set("class_accuracy", s.class_accuracy)
      .set("mean_iou", s.mean_iou)
      .set("pixels", s.pixels)
      .set("iou", per_iou)
      .set("class_accuracies", per_acc)
      .set("class_frequency", freq);
}

cv::Mat confusion_image(const ConfusionMatrix& c, const std::vector<std::string>& names) {
  const int K = int(c.classes()), cell = 36, margin = 110;
  cv::Mat img(margin + K * cell + 10, margin + K * cell + 10, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int i = 1; i <= K; ++i) {
    int64_t row = 0;
    for (int j = 0; j <= K; ++j) row += c.at(i, j);
    for (int j = 1; j <= K; ++j) {
      const double share = row ? double(c.at(i, j)) / row : 0;
      const int v = int(255 * (1 - share));
      const cv::Rect r(margin + (j - 1) * cell, margin + (i - 1) * cell, cell, cell);
      cv::rectangle(img, r, i == j ? cv::Scalar(v, 255, v) : cv::Scalar(v, v, 255), cv::FILLED);
      cv::rectangle(img, r, cv::Scalar(200, 200, 200), 1);
      if (share >= 0.005)
        cv::putText(img, std::to_string(int(std::lround(100 * share))),
                    {r.x + 6, r.y + cell / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    share > 0.5 ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    const std::string n = names[i - 1].substr(0, 12);
    cv::putText(img, n, {4, margin + (i - 1) * cell + cell / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    // Column labels written vertically: draw on a rotated strip.
    cv::Mat label(cell, margin - 6, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label, n, {2, cell / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    cv::Mat rotated;
    cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    rotated.copyTo(img(cv::Rect(margin + (i - 1) * cell, 2, cell, margin - 6)));
  }
  cv::putText(img, "true \\ predicted (% of the true class)", {4, 14}, cv::FONT_HERSHEY_SIMPLEX,
              0.35, cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  return img;
}

void write_report(const Evaluation& ev, const EvaluateOptions& o) {
  fs::create_directories(o.out);
  const auto& mv = ev.consistency;
  // The share agreeing for a prediction set, when measured (single and fused only).
  auto consistency_of = [&](const std::string& set) -> std::optional<double> {
    if (!mv) return std::nullopt;
    if (set == "single") return mv->single;
    if (set == "fused") return mv->fused;
    return std::nullopt;
  };
  io::Json sets = io::Json::object();
  for (const auto& s : ev.sets) {
    io::Json j = scores_json(s.scores, o.class_names);
    if (const auto c = consistency_of(s.name)) j.set("consistency", *c);
    sets.set(s.name, j);
  }
  io::Json report = io::Json::object()
                        .set("provenance", io::provenance_json())
                        .set("method", o.method)
                        .set("predictions", o.pred)
                        .set("ground_truth", o.gt)
                        .set("images", int64_t(ev.images.size()))
                        .set("width", ev.width)
                        .set("height", ev.height)
                        .set("ground_truth_resized", ev.resized_truth)
                        .set("classes", o.class_names)
                        .set("sets", sets);
  if (mv)
    report.set("consistency", io::Json::object()
                                  .set("keyframes", mv->keyframes)
                                  .set("views", mv->views)
                                  .set("pixels", mv->pixels)
                                  .set("occlusion_tol", mv->occlusion_tol));

  std::ostringstream md;
  md << "# Evaluation: " << o.method << "\n\n"
     << ev.images.size() << " keyframes, compared at " << ev.width << "x" << ev.height
     << (ev.resized_truth ? " (ground truth resized, nearest neighbour)" : "") << ", "
     << o.class_names.size() << " classes, void excluded. Predictions: `" << o.pred
     << "`, ground truth: `" << o.gt << "`.\n\n"
     << "## Accuracy (%, layout of the paper's Tables I and II)\n\n"
     << "| method | pixelwise | classwise | IoU | consistency |\n|---|---|---|---|---|\n";
  for (const auto& s : ev.sets) {
    const auto c = consistency_of(s.name);
    md << "| " << set_label(s.name, o.method) << " | " << pct(s.scores.pixel_accuracy) << " | "
       << pct(s.scores.class_accuracy) << " | " << pct(s.scores.mean_iou) << " | "
       << (c ? pct(*c) : "-") << " |\n";
  }
  if (mv)
    md << "\nConsistency: the share of keyframe pixels whose label equals the network's "
          "single-view label for the same surface point in a fused view (warped with the "
          "sequence poses and the keyframe depth, occlusion tolerance "
       << mv->occlusion_tol << "), averaged over " << mv->views << " (keyframe, view) pairs of "
       << mv->keyframes << " keyframes (" << mv->pixels << " pixel pairs).\n";
  md << "\n## Class-wise IoU (%, layout of the paper's Table III)\n\n| method |";
  for (const auto& n : o.class_names) md << " " << n << " |";
  md << " average |\n|---|";
  for (size_t c = 0; c <= o.class_names.size(); ++c) md << "---|";
  md << "\n| class frequency |";
  if (!ev.sets.empty())
    for (double f : ev.sets[0].scores.frequency) md << " " << pct(f) << " |";
  md << "  |\n";
  for (const auto& s : ev.sets) {
    md << "| " << set_label(s.name, o.method) << " |";
    for (const auto& v : s.scores.ious) md << " " << (v ? pct(*v) : "-") << " |";
    md << " " << pct(s.scores.mean_iou) << " |\n";
  }
  md << "\nA '-' marks a class absent from both ground truth and prediction (left out of the "
        "means). Pictures: `confusion_<set>.png`, `errors/<set>/<name>.png` (green-grey "
        "correct, red wrong, black void).\n";
  io::write_text_atomically((fs::path(o.out) / "report.md").string(), md.str());
  for (const auto& s : ev.sets)
    io::write_png((fs::path(o.out) / ("confusion_" + s.name + ".png")).string(),
                  confusion_image(s.confusion, o.class_names));
  // Per image, per set: the confusion counts (row-major [K][K+1], column 0 = no label).
  io::Json per_set = io::Json::object();
  for (const auto& s : ev.sets) {
    io::Json images = io::Json::object();
    for (size_t n = 0; n < s.per_image.size() && n < ev.images.size(); ++n)
      images.set(ev.images[n], s.per_image[n].counts());
    per_set.set(s.name, images);
  }
  io::write_text_atomically(
      (fs::path(o.out) / "confusions.json").string(),
      io::Json::object().set("classes", o.class_names).set("sets", per_set).dump() + "\n");
  // Last: a report.json means the folder is complete (scripts/study.sh keeps it).
  io::write_text_atomically((fs::path(o.out) / "report.json").string(), report.dump(2) + "\n");
}

}  // namespace mvcnet::eval
