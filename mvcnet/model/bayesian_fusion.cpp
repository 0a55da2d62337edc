#include "mvcnet/model/bayesian_fusion.h"

#include "mvcnet_ops/ops.h"

namespace mvcnet::model {

at::Tensor warped_score_sum(const at::Tensor& frame_scores, const at::Tensor& grid,
                            const at::Tensor& valid, int64_t frames_per_keyframe) {
  const int64_t F = frames_per_keyframe;
  TORCH_CHECK(F > 0 && frame_scores.size(0) % F == 0, "warped_score_sum: ", frame_scores.size(0),
              " frame score maps are not a multiple of ", F, " frames per keyframe");
  const int64_t S = frame_scores.size(0) / F, K = frame_scores.size(1);
  const int64_t h = valid.size(1), w = valid.size(2);
  return ops::warp_bilinear(frame_scores, grid, valid).view({S, F, K, h, w}).sum(1);
}

at::Tensor warped_score_sum(const at::Tensor& frame_scores, const at::Tensor& key_depth,
                            const at::Tensor& frame_depth, const at::Tensor& T_frame_key,
                            const at::Tensor& K, double occlusion_tol) {
  const int64_t F = frame_scores.size(0), H = frame_scores.size(2), W = frame_scores.size(3);
  TORCH_CHECK(frame_depth.size(0) == F && T_frame_key.size(0) == F,
              "warped_score_sum: frame_scores, frame_depth and T_frame_key must have the same "
              "number of views");
  auto Ks = K.unsqueeze(0).expand({F, 3, 3});
  auto [grid, valid] = ops::depth_warp_grid(key_depth.expand({F, 1, H, W}), T_frame_key, Ks, Ks, H,
                                            W, frame_depth, occlusion_tol);
  return warped_score_sum(frame_scores, grid, valid, F);
}

at::Tensor bayesian_fuse(const at::Tensor& scores, const at::Tensor& depth,
                         const at::Tensor& T_frame_key, const at::Tensor& K, double occlusion_tol) {
  const int64_t N = scores.size(0);
  TORCH_CHECK(depth.size(0) == N && T_frame_key.size(0) == N,
              "bayesian_fuse: scores, depth and T_frame_key must have the same number of views");
  if (N == 1) return scores;
  return scores.slice(0, 0, 1) + warped_score_sum(scores.slice(0, 1), depth.slice(0, 0, 1),
                                                  depth.slice(0, 1), T_frame_key.slice(0, 1), K,
                                                  occlusion_tol);
}

}  // namespace mvcnet::model
