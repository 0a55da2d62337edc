// mvcnet-eval's job: label predictions against ground truth, per prediction set
// ("single" and "fused" from mvcnet-fuse), with a report and pictures.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mvcnet/eval/confusion_matrix.h"
#include "mvcnet/eval/view_consistency.h"

namespace mvcnet::eval {

struct EvaluateOptions {
  // A folder with single/ and/or fused/ subfolders of <name>.png label images (what
  // mvcnet-fuse writes), or a folder of <name>.png label images itself.
  std::string pred;
  // A folder of <name>.png label images, or a folder (or file) of sequence files whose
  // keyframe labels are the ground truth (names as io::keyframe_name gives them).
  std::string gt;
  std::vector<std::string> class_names;  // K names for labels 1..K
  std::string out;                       // report folder
  std::string method = "prediction";     // the row label in report.md (e.g. FuseNet-SF3)
  // Multi-view consistency (view_consistency.h), when pred has views/: the fused
  // sequences (folders or files; empty: the files mvcnet-fuse recorded in summary.json).
  std::vector<std::string> sequences;
  double occlusion_tol = 0.05;
  bool error_maps = true;
  bool progress = true;
};

struct PredictionSet {
  std::string name;  // "single", "fused", or the folder's name
  ConfusionMatrix confusion;
  SegmentationScores scores;
  // One matrix per image, in Evaluation::images' order (their sum is `confusion`): for
  // statistics that resample the images (scripts/study_report.py's bootstrap).
  std::vector<ConfusionMatrix> per_image;
};

struct Evaluation {
  std::vector<PredictionSet> sets;
  std::vector<std::string> images;         // names evaluated
  int width = 0, height = 0;               // resolution of the comparison (the predictions')
  bool resized_truth = false;              // ground truth resized (nearest) to the predictions
  std::optional<Consistency> consistency;  // when the predictions have views/
};

// A folder mvcnet-fuse wrote (its marker) is read only when finished: its summary.json,
// written last, is there, and each set of `counts` (name -> files) holds as many as it
// counts keyframes. Returns the model's class names the summary records (empty for
// another folder, or a summary written before they were recorded).
std::vector<std::string> check_fuse_folder(const std::string& folder,
                                           const std::map<std::string, size_t>& counts);

// Errors name the file: a prediction without ground truth, unreadable images, labels
// above K, prediction sets with different images, views without their sequence file.
Evaluation evaluate_predictions(const EvaluateOptions& options);

}  // namespace mvcnet::eval
