// Segmentation scores as the paper defines them (Sec. V-B), from a confusion matrix
// c_ij (true class i, predicted j) over non-void pixels:
//   pixel accuracy  sum_i c_ii / sum_ij c_ij
//   class accuracy  mean_i c_ii / sum_j c_ij
//   IoU_i           c_ii / (sum_j c_ij + sum_j c_ji - c_ii), mean IoU = mean_i IoU_i
// The means run over the classes where the ratio is defined: class accuracy over the
// classes present in the ground truth, IoU over the classes present in the ground truth
// or the prediction (a class only predicted scores 0). On NYUDv2's test set every class
// is present, so this is the paper's 1/K sum.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <optional>
#include <vector>

namespace mvcnet::eval {

struct SegmentationScores {
  double pixel_accuracy = 0, class_accuracy = 0, mean_iou = 0;
  std::vector<std::optional<double>> class_accuracies, ious;  // per class 1..K at index 0..K-1
  std::vector<double> frequency;  // share of the ground-truth pixels per class
  int64_t pixels = 0;             // non-void ground-truth pixels counted
};

class ConfusionMatrix {
 public:
  explicit ConfusionMatrix(int64_t classes);
  // From counts() of a matrix with `classes` classes (e.g. summed over processes).
  ConfusionMatrix(int64_t classes, std::vector<int64_t> counts);
  // Labels CV_8U of equal size: truth 0 = void (skipped), 1..K; a prediction of 0 (no
  // label) counts as wrong for every class. Values above K are an error.
  void add(const cv::Mat& predicted, const cv::Mat& truth);
  void add(int64_t truth, int64_t predicted, int64_t count = 1);
  // Every count of another matrix of the same classes (std::invalid_argument otherwise).
  void add_counts(const ConfusionMatrix& other);
  int64_t classes() const { return K_; }
  // c(i, j) for true i, predicted j in 1..K; j = 0 counts unlabelled predictions.
  int64_t at(int64_t truth, int64_t predicted) const;
  SegmentationScores scores() const;
  const std::vector<int64_t>& counts() const { return c_; }  // row-major [K][K+1], column 0 = none

 private:
  int64_t K_;
  std::vector<int64_t> c_;
};

}  // namespace mvcnet::eval
