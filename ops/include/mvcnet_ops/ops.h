// Typed C++ entry points of the mvcnet custom ops. Each call goes through the
// dispatcher, so autograd, TorchScript and Python (torch.ops.mvcnet.*) all run the
// same kernels: the CPU kernels for CPU tensors, the composite (stock ATen)
// implementation on every other device (composite_on_cpu.h). Conventions: images [B,C,H,W], depth
// in metres with 0 or NaN = missing, T_a_b maps camera-b points into camera a.
#pragma once

#include <ATen/ATen.h>

#include <tuple>

namespace mvcnet::ops {

// For every keyframe pixel x: x_w = pi(K_src * T_src_key * pi^-1(x, Z_key(x))).
// Returns grid [B,H,W,2] (x, y) normalised with align_corners=True semantics
// (-1 = centre of the first source pixel, +1 = centre of the last; -2 where invalid)
// and valid [B,H,W] bool. A pixel is invalid where its depth is missing, the point is
// behind the source camera, x_w falls outside [0, W-1] x [0, H-1], or, when depth_src
// is given, the point is occluded (see docs/design.md, "Ops"). Not differentiable.
std::tuple<at::Tensor, at::Tensor> depth_warp_grid(
    const at::Tensor& depth_key, const at::Tensor& T_src_key, const at::Tensor& K_key,
    const at::Tensor& K_src, int64_t src_height, int64_t src_width,
    const c10::optional<at::Tensor>& depth_src = c10::nullopt, double occlusion_tol = 0.05);

// Bilinear sampling of src [B,C,Hs,Ws] at grid [B,H,W,2] -> [B,C,H,W]; zero where
// valid [B,H,W] is false or a tap falls outside. Equals grid_sampler_2d (bilinear,
// zeros, align_corners=True) on valid pixels. Differentiable w.r.t. src and grid.
at::Tensor warp_bilinear(const at::Tensor& src, const at::Tensor& grid, const at::Tensor& valid);

// Grid of the next coarser scale: mean of factor x factor blocks (ceil mode: border
// blocks average the fine cells that exist); a coarse cell is valid only if all its
// fine cells are. Output [B, ceil(H/f), ceil(W/f), 2] and [B, ceil(H/f), ceil(W/f)].
std::tuple<at::Tensor, at::Tensor> pool_grid(const at::Tensor& grid, const at::Tensor& valid,
                                             int64_t factor);

// Element-wise max over the valid views: feats [V,B,C,H,W], valid [V,B,H,W] ->
// pooled [B,C,H,W], view_index int64 [B,C,H,W] (-1 and 0 where no view is valid;
// ties go to the lowest view index; the first NaN wins, as in torch.max). The gradient goes to
// the winning view only.
std::tuple<at::Tensor, at::Tensor> view_max_pool(const at::Tensor& feats, const at::Tensor& valid);

// labels int64 [B,H,W] -> [B, ceil(H/f), ceil(W/f)]: each output takes the label of a
// uniformly chosen non-void pixel of its block (void only if the whole block is void).
// seed >= 0 gives a result that depends on the seed only (not on the thread count);
// seed = -1 draws the seed from ATen's default CPU generator (torch.manual_seed).
at::Tensor stochastic_label_pool(const at::Tensor& labels, int64_t factor, int64_t void_label = 0,
                                 int64_t seed = -1);

}  // namespace mvcnet::ops
