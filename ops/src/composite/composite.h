// The composite implementation of every op and backward op: stock ATen operations
// only, so it runs on every device ATen runs on. Registered for every backend under
// CompositeExplicitAutograd (a backend with its own kernels, the CPU, takes those
// instead) and called by the CPU router when mvcnet_ops/composite_on_cpu.h says so.
// Each function has its op's exact signature and contract (ops.h); each checks
// shapes, dtypes and devices itself, since InferenceMode calls reach it without the
// autograd kernels. Integer and index work is int64, so there is no 2^31 limit here.
#pragma once

#include <ATen/ATen.h>

#include <array>
#include <tuple>

namespace mvcnet::ops::composite {

std::tuple<at::Tensor, at::Tensor> depth_warp_grid(const at::Tensor& depth_key,
                                                   const at::Tensor& T_src_key,
                                                   const at::Tensor& K_key, const at::Tensor& K_src,
                                                   int64_t src_height, int64_t src_width,
                                                   const c10::optional<at::Tensor>& depth_src,
                                                   double occlusion_tol);

at::Tensor warp_bilinear(const at::Tensor& src, const at::Tensor& grid, const at::Tensor& valid);

std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward(const at::Tensor& grad_out,
                                                          const at::Tensor& src,
                                                          const at::Tensor& grid,
                                                          const at::Tensor& valid,
                                                          std::array<bool, 2> output_mask);

std::tuple<at::Tensor, at::Tensor> pool_grid(const at::Tensor& grid, const at::Tensor& valid,
                                             int64_t factor);

at::Tensor pool_grid_backward(const at::Tensor& grad_coarse, const at::Tensor& valid_coarse,
                              int64_t fine_height, int64_t fine_width, int64_t factor);

std::tuple<at::Tensor, at::Tensor> view_max_pool(const at::Tensor& feats, const at::Tensor& valid);

at::Tensor view_max_pool_backward(const at::Tensor& grad_pooled, const at::Tensor& view_index,
                                  int64_t num_views);

at::Tensor stochastic_label_pool(const at::Tensor& labels, int64_t factor, int64_t void_label,
                                 int64_t seed);

}  // namespace mvcnet::ops::composite
