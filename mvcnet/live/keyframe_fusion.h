// One keyframe's Bayesian fusion while its views arrive (paper eq. 8, the rule of
// model/bayesian_fusion.h): the keyframe's class scores plus every view's scores warped
// into it. Views are taken in offset order, in chunks of `batch` views summed by one
// model::warped_score_sum call, as mvcnet-fuse sums them: a chunk is warped as soon as all
// its views are known (the warp needs the keyframe's depth, not its scores), so at most
// one chunk of views' scores waits at any time, however late the keyframe's own scores
// come. The keyframe's scores plus the chunks' sums, added in order once all are in, are
// mvcnet-fuse's fused scores bit for bit. A view skipped for labels (not segmented) is
// left out of the chunks.
#pragma once

#include <ATen/ATen.h>
#include <Eigen/Core>

#include <functional>
#include <optional>
#include <vector>

#include "mvcnet/io/sequence_file.h"

namespace mvcnet::live {

// A segmented frame at the model's resolution, on the predictor's device.
struct ViewScores {
  at::Tensor scores;  // [1,K,h,w]
  at::Tensor depth;   // [1,1,h,w] metres (nearest-neighbour resized, the network's input)
};

enum class ViewStatus { kUnknown, kSkipped, kReady };
// The segmentation status of frame `index` (and its scores when kReady).
using ScoresLookup = std::function<std::pair<ViewStatus, const ViewScores*>(int index)>;

class KeyframeFusion {
 public:
  // `key_depth` [1,1,h,w] the keyframe's depth at the model's resolution (the network's
  // input), `K` [3,3] the intrinsics there, both on the predictor's device.
  // `first_view`: the lowest frame index a view can have (keyframe - radius).
  KeyframeFusion(int keyframe, int first_view, at::Tensor key_depth, at::Tensor K,
                 double occlusion_tol, int batch);
  int keyframe() const { return keyframe_; }

  // The views in offset order (sequence frames, offsets relative to the keyframe): one at
  // a time (chained poses) or all at once (aligned), then views_final().
  void add_view(const io::SequenceFrame& view);
  void views_final() { views_final_ = true; }
  bool has_final_views() const { return views_final_; }

  // Fuses every complete chunk that can be fused now; true once the keyframe is done:
  // its own status known, its views final and each of them known (the last, partial
  // chunk fused too). Call again whenever a status may have changed.
  bool advance(const ScoresLookup& lookup);

  // The lowest frame index of a view whose status this keyframe may still ask for (its
  // own status aside: key_pending()).
  int lowest_needed() const;
  bool key_pending() const { return !key_known_; }
  bool labelled() const { return key_.has_value(); }  // the keyframe itself was segmented
  const at::Tensor& single_scores() const { return key_->scores; }  // [1,K,h,w]
  const at::Tensor& fused_scores() const { return fused_; }         // [1,K,h,w]
  // The views whose scores were fused, in offset order (the sequence file's frames).
  const std::vector<io::SequenceFrame>& fused_views() const { return fused_views_; }
  int skipped_views() const { return skipped_views_; }  // views not segmented (left out)

 private:
  void fuse(const std::vector<const ViewScores*>& chunk,
            const std::vector<io::SequenceFrame>& views);
  int keyframe_, first_view_;
  at::Tensor key_depth_, K_;
  double occlusion_tol_;
  int batch_;
  bool views_final_ = false, key_known_ = false;
  std::optional<ViewScores> key_;
  std::vector<at::Tensor> chunk_sums_;  // [1,K,h,w] each, in chunk order
  at::Tensor fused_;
  bool done_ = false;
  std::vector<io::SequenceFrame> views_, fused_views_;
  size_t next_ = 0;  // views_[0, next_) are fused or skipped
  int skipped_views_ = 0;
};

// T_frame_key as mvcnet-fuse gives it to the warp: the inverse of T_key_frame, float.
at::Tensor frame_key_pose(const Eigen::Matrix4d& T_key_frame);

}  // namespace mvcnet::live
