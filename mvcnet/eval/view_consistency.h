// Multi-view consistency of label predictions: the paper's claim (4), "consistent
// semantic mapping", measured. A keyframe's predicted label at a pixel is compared with
// the label the network predicts for the same surface point in another view: the pixel
// is lifted with the keyframe depth, moved into the view with the sequence pose and
// projected to the nearest pixel. A pair counts where both depths are valid, the point
// lies in front of the view's camera and inside its image, and the view's depth there is
// the point's (|z - D_view| <= tol * D_view; stricter than the fusion's test, which
// accepts any bilinear neighbour and missing depth). Consistency is the share of counted
// pairs whose labels agree, averaged over the (keyframe, view) pairs, each weighing the
// same. Fused labels contain the views they are compared with: their score is partly
// circular (docs/design.md, Evaluation).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <map>
#include <string>

#include "mvcnet/geometry/pinhole.h"

namespace mvcnet::eval {

struct Agreement {
  int64_t agree = 0, compared = 0;
};

// key_labels, view_labels CV_8U; key_depth, view_depth CV_32F metres (0, negative or
// non-finite: invalid); all four of the camera's size. T_key_view: the view's pose in
// the keyframe (io::SequenceFrame::T_key_frame).
Agreement label_agreement(const cv::Mat& key_labels, const cv::Mat& key_depth,
                          const cv::Mat& view_labels, const cv::Mat& view_depth,
                          const geometry::Pinhole& camera, const Eigen::Matrix4d& T_key_view,
                          double occlusion_tol);

struct ConsistencyOptions {
  // mvcnet-fuse's output: single/ and fused/ keyframe labels, views/<name>/<frame>.png
  // (every fused view's own prediction; <frame> indexes the sequence file's frames).
  std::string pred;
  // Keyframe name -> its sequence file (mvcnet-fuse's summary.json "sequence_files", or
  // the sequence files found in eval's --sequences).
  std::map<std::string, std::string> sequence_files;
  double occlusion_tol = 0.05;  // model.occlusion_tol's default
  bool progress = true;
};

struct Consistency {
  // Mean over (keyframe, view) pairs with a compared pixel of the share agreeing; the
  // keyframe's single-view labels (single) or its fused labels (fused) against the
  // view's single-view prediction.
  double single = 0, fused = 0;
  int64_t keyframes = 0, views = 0;  // views: the (keyframe, view) pairs averaged
  int64_t pixels = 0;                // pixel pairs compared, summed over them
  double occlusion_tol = 0.05;
};

// Errors name the file: a keyframe without its sequence file, a view file whose name is
// no frame of the sequence, images of another size than the keyframe's labels.
Consistency multi_view_consistency(const ConsistencyOptions& options);

// The keyframe -> sequence file map mvcnet-fuse recorded in PRED/summary.json (empty
// when it recorded none).
std::map<std::string, std::string> fused_sequence_files(const std::string& pred);

}  // namespace mvcnet::eval
