#include "mvcnet/eval/vertex_labels.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"

namespace mvcnet::eval {

namespace fs = std::filesystem;

std::vector<int64_t> read_vertex_labels(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the vertex labels");
  std::vector<int64_t> labels;
  int64_t line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    int64_t v = 0;
    const auto [end, ec] = std::from_chars(line.data(), line.data() + line.size(), v);
    if (line.empty() || ec != std::errc() || end != line.data() + line.size() || v < 0)
      throw std::runtime_error(path + ":" + std::to_string(line_no) +
                               ": expected one class id (a whole number >= 0) per line, got '" +
                               line.substr(0, 40) + "'");
    labels.push_back(v);
  }
  return labels;
}

void write_vertex_labels(const std::string& path, const std::vector<int64_t>& labels) {
  std::string text;
  text.reserve(labels.size() * 3);
  for (const int64_t l : labels) text += std::to_string(l) + "\n";
  io::write_text_atomically(path, text);
}

void add_vertex_labels(ConfusionMatrix& m, const std::vector<int64_t>& predicted,
                       const std::vector<int64_t>& truth, const std::string& scene) {
  if (predicted.size() != truth.size())
    throw std::invalid_argument(scene + ": " + std::to_string(predicted.size()) +
                                " predicted labels for " + std::to_string(truth.size()) +
                                " vertices (one per vertex of the same mesh, in its order)");
  const int64_t K = m.classes();
  for (size_t i = 0; i < truth.size(); ++i) {
    const int64_t t = truth[i], p = predicted[i];
    if (t < 1 || t > K) continue;        // void or not evaluated
    m.add(t, p >= 1 && p <= K ? p : 0);  // outside the set: a miss, never a false positive
  }
}

VertexScores score_vertex_label_folders(const std::string& pred_dir, const std::string& truth_dir,
                                        int64_t classes) {
  for (const auto& [dir, what] : {std::pair{pred_dir, "predictions"}, {truth_dir, "ground truth"}})
    if (!fs::is_directory(dir)) throw std::runtime_error(dir + ": no such folder (" + what + ")");
  ConfusionMatrix m(classes);
  VertexScores s;
  std::vector<fs::path> scenes;
  for (const auto& e : fs::directory_iterator(truth_dir))
    if (e.path().extension() == ".txt") scenes.push_back(e.path());
  std::sort(scenes.begin(), scenes.end());
  if (scenes.empty()) throw std::runtime_error(truth_dir + ": no <scene>.txt vertex label files");
  for (const auto& t : scenes) {
    const fs::path p = fs::path(pred_dir) / t.filename();
    if (!fs::is_regular_file(p))
      throw std::runtime_error(p.string() + ": missing; every scene of " + truth_dir +
                               " needs its predictions");
    const auto truth = read_vertex_labels(t.string());
    add_vertex_labels(m, read_vertex_labels(p.string()), truth, p.string());
    for (const int64_t l : truth) s.ignored += l < 1 || l > classes;
    s.vertices += int64_t(truth.size());
    ++s.scenes;
  }
  s.scores = m.scores();
  return s;
}

std::string vertex_scores_table(const VertexScores& s, const std::vector<std::string>& names) {
  std::string head = "| mean IoU |", rule = "|---|", row;
  char b[32];
  std::snprintf(b, sizeof b, " %.2f |", 100 * s.scores.mean_iou);
  row = "|" + std::string(b);
  for (size_t c = 0; c < names.size(); ++c) {
    head += " " + names[c] + " |";
    rule += "---|";
    if (c < s.scores.ious.size() && s.scores.ious[c]) {
      std::snprintf(b, sizeof b, " %.2f |", 100 * *s.scores.ious[c]);
      row += b;
    } else {
      row += " - |";
    }
  }
  return "IoU (%) over " + std::to_string(s.scenes) + " scenes, " + std::to_string(s.vertices) +
         " vertices (" + std::to_string(s.ignored) +
         " outside the evaluated classes, ignored); ScanNet 3D benchmark rules\n\n" + head + "\n" +
         rule + "\n" + row + "\n";
}

io::Json vertex_scores_json(const VertexScores& s, const std::vector<std::string>& names) {
  auto ious = io::Json::object();
  for (size_t c = 0; c < names.size(); ++c)
    ious.set(names[c], c < s.scores.ious.size() && s.scores.ious[c] ? io::Json(*s.scores.ious[c])
                                                                    : io::Json());
  return io::Json::object()
      .set("rules", "ScanNet 3D semantic label benchmark")
      .set("scenes", s.scenes)
      .set("vertices", s.vertices)
      .set("ignored", s.ignored)
      .set("mean_iou", s.scores.mean_iou)
      .set("iou", ious);
}

}  // namespace mvcnet::eval
