#pragma once

#include <torch/torch.h>

namespace mvcnet::fusion {

// Bayesian fusion of N views into view 0 (the keyframe), paper eq. 8: the fused
// scores are view 0's scores plus the other views' scores warped into it with the
// keyframe depth and poses (softmax of the sum = normalised product of the views'
// probabilities). Pixels that a view does not see (no depth, outside, occluded) get
// nothing from it. scores [N,K,H,W], depth [N,1,H,W] metres, T_frame_key [N,4,4]
// (entry 0 unused), K [3,3] shared intrinsics -> [1,K,H,W].
torch::Tensor bayesian_fuse(const torch::Tensor& scores, const torch::Tensor& depth,
                            const torch::Tensor& T_frame_key, const torch::Tensor& K,
                            double occlusion_tol = 0.05);

// The other views' part of the fused scores: frame scores [F,K,H,W] warped into the
// keyframe (its depth [1,1,H,W]) with frame depths [F,1,H,W], T_frame_key [F,4,4] and
// shared intrinsics K [3,3], summed over the views -> [1,K,H,W]. Fusing many views in
// chunks adds these sums to the keyframe's scores.
torch::Tensor warped_score_sum(const torch::Tensor& frame_scores, const torch::Tensor& key_depth,
                               const torch::Tensor& frame_depth, const torch::Tensor& T_frame_key,
                               const torch::Tensor& K, double occlusion_tol = 0.05);

}  // namespace mvcnet::fusion
