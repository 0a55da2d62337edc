#include "mvcnet/fusion/bayesian_fusion.h"

#include "mvcnet_ops/ops.h"

namespace mvcnet::fusion {

torch::Tensor bayesian_fuse(const torch::Tensor& scores, const torch::Tensor& depth,
                            const torch::Tensor& T_frame_key, const torch::Tensor& K,
                            double occlusion_tol) {
  const int64_t N = scores.size(0), H = scores.size(2), W = scores.size(3);
  TORCH_CHECK(depth.size(0) == N && T_frame_key.size(0) == N,
              "bayesian_fuse: scores, depth and T_frame_key must have the same number of views");
  if (N == 1) return scores;
  return scores.slice(0, 0, 1) + warped_score_sum(scores.slice(0, 1), depth.slice(0, 0, 1),
                                                  depth.slice(0, 1), T_frame_key.slice(0, 1), K,
                                                  occlusion_tol);
}

torch::Tensor warped_score_sum(const torch::Tensor& frame_scores, const torch::Tensor& key_depth,
                               const torch::Tensor& frame_depth, const torch::Tensor& T_frame_key,
                               const torch::Tensor& K, double occlusion_tol) {
  const int64_t F = frame_scores.size(0), H = frame_scores.size(2), W = frame_scores.size(3);
  TORCH_CHECK(frame_depth.size(0) == F && T_frame_key.size(0) == F,
              "warped_score_sum: frame_scores, frame_depth and T_frame_key must have the same "
              "number of views");
  auto Ks = K.unsqueeze(0).expand({F, 3, 3});
  auto [grid, valid] = ops::depth_warp_grid(key_depth.expand({F, 1, H, W}), T_frame_key, Ks, Ks, H,
                                            W, frame_depth, occlusion_tol);
  return ops::warp_bilinear(frame_scores, grid, valid).sum(0, /*keepdim=*/true);
}

}  // namespace mvcnet::fusion
