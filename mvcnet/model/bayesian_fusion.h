// Bayesian fusion of views into a keyframe (paper eq. 8), written once: the keyframe's
// class scores plus the other views' scores warped into it (softmax of the sum = the
// normalised product of the views' probabilities). Pixels a view does not see (no
// depth, outside, occluded) get nothing from it. The Bayesian training variant, the
// fusion of sequences and the exported model's fuse() all use this rule (the export's
// TorchScript copy is tested against bayesian_fuse).
#pragma once

#include <ATen/ATen.h>

namespace mvcnet::model {

// The frames' part of the fused scores: frame_scores [S*F,K,h,w] (F frames per keyframe,
// keyframe-major) warped with grid [S*F,h,w,2] / valid [S*F,h,w] and summed per
// keyframe -> [S,K,h,w].
at::Tensor warped_score_sum(const at::Tensor& frame_scores, const at::Tensor& grid,
                            const at::Tensor& valid, int64_t frames_per_keyframe);

// The same for F frames of one keyframe with the warp computed from depth: frame scores
// [F,K,H,W], keyframe depth [1,1,H,W], frame depths [F,1,H,W] (occlusion test),
// T_frame_key [F,4,4], shared intrinsics K [3,3] -> [1,K,H,W]. Fusing many views in
// chunks adds these sums to the keyframe's scores.
at::Tensor warped_score_sum(const at::Tensor& frame_scores, const at::Tensor& key_depth,
                            const at::Tensor& frame_depth, const at::Tensor& T_frame_key,
                            const at::Tensor& K, double occlusion_tol = 0.05);

// N views fused into view 0 (the keyframe): scores [N,K,H,W], depth [N,1,H,W] metres,
// T_frame_key [N,4,4] (entry 0 unused), K [3,3] shared intrinsics -> [1,K,H,W].
at::Tensor bayesian_fuse(const at::Tensor& scores, const at::Tensor& depth,
                         const at::Tensor& T_frame_key, const at::Tensor& K,
                         double occlusion_tol = 0.05);

}  // namespace mvcnet::model
