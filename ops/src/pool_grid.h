#pragma once

#include <ATen/ATen.h>

namespace mvcnet::ops::detail {

// Shapes, dtypes and factor, called by the autograd kernel and by every backend kernel
// (which InferenceMode reaches directly).
void check_pool_grid_args(const at::Tensor& grid, const at::Tensor& valid, int64_t factor);

// Devices (backend.h): valid on grid's device, one with a backend. Called by the
// autograd kernel only, after check_pool_grid_args.
void check_pool_grid_devices(const at::Tensor& grid, const at::Tensor& valid);

// The backward op's arguments: grad_coarse and valid_coarse as the forward's outputs for
// a fine grid of fine_height x fine_width.
void check_pool_grid_backward_args(const at::Tensor& grad_coarse, const at::Tensor& valid_coarse,
                                   int64_t fine_height, int64_t fine_width, int64_t factor);

// mvcnet::_pool_grid_backward: d coarse grid / d fine grid (each fine cell of a valid
// coarse cell receives 1/count of its gradient).
at::Tensor pool_grid_backward(const at::Tensor& grad_coarse, const at::Tensor& valid_coarse,
                              int64_t fine_height, int64_t fine_width, int64_t factor);

}  // namespace mvcnet::ops::detail
