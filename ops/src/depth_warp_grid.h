#pragma once

#include <ATen/ATen.h>

namespace mvcnet::ops::detail {

// Shapes, dtypes and devices; values of the small pose and intrinsics tensors are
// checked by the backend kernels, which can read them cheaply.
void check_depth_warp_grid_args(const at::Tensor& depth_key, const at::Tensor& T_src_key,
                                const at::Tensor& K_key, const at::Tensor& K_src,
                                int64_t src_height, int64_t src_width,
                                const c10::optional<at::Tensor>& depth_src, double occlusion_tol);

}  // namespace mvcnet::ops::detail
