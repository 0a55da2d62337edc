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
  auto Ks = K.unsqueeze(0).expand({N - 1, 3, 3});
  auto [grid, valid] =
      ops::depth_warp_grid(depth.slice(0, 0, 1).expand({N - 1, 1, H, W}), T_frame_key.slice(0, 1),
                           Ks, Ks, H, W, depth.slice(0, 1), occlusion_tol);
  auto warped = ops::warp_bilinear(scores.slice(0, 1), grid, valid);
  return scores.slice(0, 0, 1) + warped.sum(0, /*keepdim=*/true);
}

}  // namespace mvcnet::fusion
