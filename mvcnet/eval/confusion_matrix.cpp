#include "mvcnet/eval/confusion_matrix.h"

#include <stdexcept>
#include <string>

namespace mvcnet::eval {

ConfusionMatrix::ConfusionMatrix(int64_t classes) : K_(classes) {
  if (classes < 1 || classes > 255)
    throw std::invalid_argument("ConfusionMatrix: classes must be in [1, 255], got " +
                                std::to_string(classes));
  c_.assign(K_ * (K_ + 1), 0);
}

ConfusionMatrix::ConfusionMatrix(int64_t classes, std::vector<int64_t> counts)
    : ConfusionMatrix(classes) {
  if (int64_t(counts.size()) != K_ * (K_ + 1))
    throw std::invalid_argument("ConfusionMatrix: " + std::to_string(counts.size()) +
                                " counts for " + std::to_string(K_) + " classes (expected " +
                                std::to_string(K_ * (K_ + 1)) + ")");
  c_ = std::move(counts);
}

void ConfusionMatrix::add(int64_t truth, int64_t predicted, int64_t count) {
  if (truth < 0 || truth > K_ || predicted < 0 || predicted > K_)
    throw std::out_of_range("ConfusionMatrix: label outside 0.." + std::to_string(K_) + " (truth " +
                            std::to_string(truth) + ", predicted " + std::to_string(predicted) +
                            ")");
  if (truth == 0) return;
  c_[(truth - 1) * (K_ + 1) + predicted] += count;
}

void ConfusionMatrix::add(const cv::Mat& predicted, const cv::Mat& truth) {
  if (predicted.type() != CV_8U || truth.type() != CV_8U)
    throw std::invalid_argument("ConfusionMatrix::add: labels must be 8-bit single-channel");
  if (predicted.size() != truth.size())
    throw std::invalid_argument("ConfusionMatrix::add: prediction is " +
                                std::to_string(predicted.cols) + "x" +
                                std::to_string(predicted.rows) + ", ground truth " +
                                std::to_string(truth.cols) + "x" + std::to_string(truth.rows));
  std::vector<int64_t> local(256 * 256, 0);
  for (int y = 0; y < truth.rows; ++y) {
    const uint8_t *t = truth.ptr<uint8_t>(y), *p = predicted.ptr<uint8_t>(y);
    for (int x = 0; x < truth.cols; ++x) ++local[t[x] * 256 + p[x]];
  }
  for (int t = 1; t < 256; ++t)
    for (int p = 0; p < 256; ++p)
      if (local[t * 256 + p]) {
        if (t > K_ || p > K_)
          throw std::out_of_range("ConfusionMatrix::add: label " + std::to_string(t > K_ ? t : p) +
                                  " in the " + (t > K_ ? "ground truth" : "prediction") +
                                  " is above the number of classes (" + std::to_string(K_) + ")");
        add(t, p, local[t * 256 + p]);
      }
}

void ConfusionMatrix::add_counts(const ConfusionMatrix& other) {
  if (other.K_ != K_)
    throw std::invalid_argument("ConfusionMatrix::add_counts: " + std::to_string(other.K_) +
                                " classes added to a matrix of " + std::to_string(K_));
  for (size_t i = 0; i < c_.size(); ++i) c_[i] += other.c_[i];
}

int64_t ConfusionMatrix::at(int64_t truth, int64_t predicted) const {
  return c_.at((truth - 1) * (K_ + 1) + predicted);
}

SegmentationScores ConfusionMatrix::scores() const {
  SegmentationScores s;
  std::vector<int64_t> row(K_, 0), col(K_, 0);
  int64_t diag = 0;
  for (int64_t i = 0; i < K_; ++i)
    for (int64_t j = 0; j <= K_; ++j) {
      const int64_t v = c_[i * (K_ + 1) + j];
      row[i] += v;
      if (j > 0) col[j - 1] += v;
      if (j == i + 1) diag += v;
      s.pixels += v;
    }
  s.pixel_accuracy = s.pixels ? double(diag) / s.pixels : 0;
  double acc_sum = 0, iou_sum = 0;
  int acc_n = 0, iou_n = 0;
  for (int64_t i = 0; i < K_; ++i) {
    const int64_t d = c_[i * (K_ + 1) + i + 1];
    s.frequency.push_back(s.pixels ? double(row[i]) / s.pixels : 0);
    if (row[i] > 0) {
      s.class_accuracies.push_back(double(d) / row[i]);
      acc_sum += *s.class_accuracies.back(), ++acc_n;
    } else {
      s.class_accuracies.push_back(std::nullopt);
    }
    const int64_t uni = row[i] + col[i] - d;
    if (uni > 0) {
      s.ious.push_back(double(d) / uni);
      iou_sum += *s.ious.back(), ++iou_n;
    } else {
      s.ious.push_back(std::nullopt);
    }
  }
  s.class_accuracy = acc_n ? acc_sum / acc_n : 0;
  s.mean_iou = iou_n ? iou_sum / iou_n : 0;
  return s;
}

}  // namespace mvcnet::eval
