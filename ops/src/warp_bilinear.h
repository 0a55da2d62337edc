#pragma once

#include <ATen/ATen.h>

#include <array>
#include <tuple>

namespace mvcnet::ops::detail {

// Shapes and dtypes, called by the autograd kernel and by every backend kernel (which
// InferenceMode reaches directly).
void check_warp_bilinear_args(const at::Tensor& src, const at::Tensor& grid,
                              const at::Tensor& valid);

// Devices (backend.h): grid and valid on src's device, one with a backend. Called by
// the autograd kernel only, after check_warp_bilinear_args.
void check_warp_bilinear_devices(const at::Tensor& src, const at::Tensor& grid,
                                 const at::Tensor& valid);

// The backward op's arguments: those of the forward, and grad_out of the output's shape.
void check_warp_bilinear_backward_args(const at::Tensor& grad_out, const at::Tensor& src,
                                       const at::Tensor& grid, const at::Tensor& valid);

// mvcnet::_warp_bilinear_backward: gradients w.r.t. src and grid (each only where
// output_mask asks for it; an undefined tensor otherwise).
std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward(const at::Tensor& grad_out,
                                                          const at::Tensor& src,
                                                          const at::Tensor& grid,
                                                          const at::Tensor& valid,
                                                          std::array<bool, 2> output_mask);

}  // namespace mvcnet::ops::detail
