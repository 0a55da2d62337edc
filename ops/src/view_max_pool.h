#pragma once

#include <ATen/ATen.h>

namespace mvcnet::ops::detail {

// Shapes and dtypes, called by the autograd kernel and by every backend kernel (which
// InferenceMode reaches directly).
void check_view_max_pool_args(const at::Tensor& feats, const at::Tensor& valid);

// Devices (backend.h): valid on feats' device, one with a backend. Called by the
// autograd kernel only, after check_view_max_pool_args.
void check_view_max_pool_devices(const at::Tensor& feats, const at::Tensor& valid);

// The backward op's arguments: grad_pooled and view_index of one [B,C,H,W] shape.
void check_view_max_pool_backward_args(const at::Tensor& grad_pooled, const at::Tensor& view_index,
                                       int64_t num_views);

// mvcnet::_view_max_pool_backward: [V,B,C,H,W] gradient, grad_pooled at the winning
// view of every element, 0 elsewhere.
at::Tensor view_max_pool_backward(const at::Tensor& grad_pooled, const at::Tensor& view_index,
                                  int64_t num_views);

// Every view of feats [V,B,C,H,W] channels-last ([V,B,H,W,C] in memory) and not also
// NCHW-contiguous (C or H*W of 1): the layout every backend keeps for the outputs.
bool views_channels_last(const at::Tensor& feats);

}  // namespace mvcnet::ops::detail
