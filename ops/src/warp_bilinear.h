#pragma once

#include <ATen/ATen.h>

#include <array>
#include <tuple>

namespace mvcnet::ops::detail {

void check_warp_bilinear_args(const at::Tensor& src, const at::Tensor& grid,
                              const at::Tensor& valid);

// mvcnet::_warp_bilinear_backward: gradients w.r.t. src and grid (each only where
// output_mask asks for it; an undefined tensor otherwise).
std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward(const at::Tensor& grad_out,
                                                          const at::Tensor& src,
                                                          const at::Tensor& grid,
                                                          const at::Tensor& valid,
                                                          std::array<bool, 2> output_mask);

}  // namespace mvcnet::ops::detail
