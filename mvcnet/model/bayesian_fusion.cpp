#include "mvcnet/model/bayesian_fusion.h"

#include "mvcnet_ops/ops.h"

namespace mvcnet::model {
namespace {

// [S*F,K,h,w] -> the sum over each keyframe's F frames, [S,K,h,w], in the input's layout.
// Channels-last is summed as the [S,F,h*w*K] array it is in memory: ATen's sum over dim 1
// of the 5-D view is 8x slower there (measured at 320x240, K = 13).
at::Tensor sum_over_frames(const at::Tensor& warped, int64_t S, int64_t F) {
  const int64_t K = warped.size(1), h = warped.size(2), w = warped.size(3);
  if (warped.is_contiguous() || !warped.is_contiguous(at::MemoryFormat::ChannelsLast))
    return warped.view({S, F, K, h, w}).sum(1);
  return warped.permute({0, 2, 3, 1})
      .view({S, F, h * w * K})
      .sum(1)
      .view({S, h, w, K})
      .permute({0, 3, 1, 2});
}

}  // namespace

at::Tensor warped_score_sum(const at::Tensor& frame_scores, const at::Tensor& grid,
                            const at::Tensor& valid, int64_t frames_per_keyframe) {
  const int64_t F = frames_per_keyframe;
  TORCH_CHECK(F > 0 && frame_scores.size(0) % F == 0, "warped_score_sum: ", frame_scores.size(0),
              " frame score maps are not a multiple of ", F, " frames per keyframe");
  const int64_t S = frame_scores.size(0) / F, K = frame_scores.size(1);
  const int64_t h = valid.size(1), w = valid.size(2);
  const auto warped = ops::warp_bilinear(frame_scores, grid, valid);
  TORCH_CHECK(warped.size(2) == h && warped.size(3) == w && warped.size(1) == K,
              "warped_score_sum: unexpected warped shape ", warped.sizes());
  return sum_over_frames(warped, S, F);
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
