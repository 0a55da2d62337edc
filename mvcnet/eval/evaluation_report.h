// The files a person reads after mvcnet-eval.
#pragma once

#include <string>

#include "mvcnet/eval/evaluate_predictions.h"
#include "mvcnet/io/json.h"

namespace mvcnet::eval {

// OUT/report.json, OUT/report.md (tables in the layout of the paper's Tables I-III:
// pixelwise / classwise / IoU per prediction set, class-wise IoU with the class
// frequencies) and OUT/confusion_<set>.png (row-normalised); all written atomically.
void write_report(const Evaluation& evaluation, const EvaluateOptions& options);

io::Json scores_json(const SegmentationScores& s, const std::vector<std::string>& class_names);

// The confusion matrix as a picture: cell (i, j) = share of class i's pixels predicted
// j, with the class names along both axes.
cv::Mat confusion_image(const ConfusionMatrix& c, const std::vector<std::string>& class_names);

}  // namespace mvcnet::eval
