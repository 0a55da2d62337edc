// Per-vertex labels as the ScanNet 3D semantic label benchmark takes them (one class id
// per line, in the mesh's vertex order, one file per scene) and its scoring rules: one
// confusion matrix summed over all scenes before IoU; a true vertex whose class is
// outside the evaluated set (0 = void, or above K) is ignored; a prediction outside the
// set (or none: 0) counts as a miss of the true class; false positives are counted on
// evaluated true vertices only; IoU = TP / (TP + FP + FN), and a class with no true and
// no predicted vertex has no IoU (left out of the mean, not scored 0).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mvcnet/eval/confusion_matrix.h"
#include "mvcnet/io/json.h"

namespace mvcnet::eval {

// One integer per line (blank lines and '#' comments are refused: the line number is the
// vertex index). Errors name the file and the line.
std::vector<int64_t> read_vertex_labels(const std::string& path);
// The same format, written atomically.
void write_vertex_labels(const std::string& path, const std::vector<int64_t>& labels);

// Adds one scene's vertices to `m` by the benchmark's rules. The two lists must have one
// entry per vertex of the same mesh (std::invalid_argument naming `scene` otherwise).
void add_vertex_labels(ConfusionMatrix& m, const std::vector<int64_t>& predicted,
                       const std::vector<int64_t>& truth, const std::string& scene);

struct VertexScores {
  SegmentationScores scores;  // over all scenes' vertices (ious: nullopt = no IoU)
  int64_t scenes = 0, vertices = 0, ignored = 0;  // ignored: true vertices outside the set
};

// Every `<scene>.txt` of `truth_dir` against the file of the same name in `pred_dir`
// (a scene without a prediction file is an error: the benchmark scores every scene).
VertexScores score_vertex_label_folders(const std::string& pred_dir, const std::string& truth_dir,
                                        int64_t classes);

// The benchmark's printout: per-class IoU ("-" where a class has none) and the mean, as
// a Markdown table; and the same numbers as JSON (null where no IoU).
std::string vertex_scores_table(const VertexScores& s, const std::vector<std::string>& names);
io::Json vertex_scores_json(const VertexScores& s, const std::vector<std::string>& names);

}  // namespace mvcnet::eval
