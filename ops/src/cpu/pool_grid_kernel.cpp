#include <ATen/Parallel.h>
#include <torch/library.h>

#include "../composite/composite.h"
#include "../math/block_pooling.h"
#include "../math/grid_math.h"
#include "../math/size_math.h"
#include "../pool_grid.h"
#include "route.h"

namespace mvcnet::ops::detail {
namespace {

std::tuple<at::Tensor, at::Tensor> pool_grid_cpu(const at::Tensor& grid_in,
                                                 const at::Tensor& valid_in, int64_t f) {
  check_pool_grid_args(grid_in, valid_in, f);
  auto grid = grid_in.contiguous();
  auto valid = valid_in.contiguous();
  const int64_t B = grid.size(0), H = grid.size(1), W = grid.size(2);
  const int64_t Hc = ceil_div(H, f), Wc = ceil_div(W, f);
  auto out = at::empty({B, Hc, Wc, 2}, grid.options());
  auto out_valid = at::empty({B, Hc, Wc}, valid.options());
  if (out_valid.numel() == 0) return {out, out_valid};
  AT_DISPATCH_FLOATING_TYPES(grid.scalar_type(), "pool_grid_cpu", [&] {
    const scalar_t* g = grid.data_ptr<scalar_t>();
    const bool* v = valid.data_ptr<bool>();
    scalar_t* og = out.data_ptr<scalar_t>();
    bool* ov = out_valid.data_ptr<bool>();
    at::parallel_for(0, B * Hc * Wc, 256, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        const int64_t b = i / (Hc * Wc), yc = (i / Wc) % Hc, xc = i % Wc;
        ov[i] = pool_grid_cell(g, v, b, H, W, f, yc, xc, og + 2 * i);
      }
    });
  });
  return {out, out_valid};
}

at::Tensor pool_grid_backward_cpu(const at::Tensor& grad_coarse_in,
                                  const at::Tensor& valid_coarse_in, int64_t H, int64_t W,
                                  int64_t f) {
  check_pool_grid_backward_args(grad_coarse_in, valid_coarse_in, H, W, f);
  auto gc = grad_coarse_in.contiguous();
  auto vc = valid_coarse_in.contiguous();
  const int64_t B = gc.size(0), Hc = gc.size(1), Wc = gc.size(2);
  auto grad = at::empty({B, H, W, 2}, gc.options());
  if (grad.numel() == 0) return grad;
  AT_DISPATCH_FLOATING_TYPES(gc.scalar_type(), "pool_grid_backward_cpu", [&] {
    const scalar_t* g = gc.data_ptr<scalar_t>();
    const bool* v = vc.data_ptr<bool>();
    scalar_t* out = grad.data_ptr<scalar_t>();
    at::parallel_for(0, B * H, 16, [&](int64_t begin, int64_t end) {
      for (int64_t r = begin; r < end; ++r) {
        const int64_t b = r / H, y = r % H, yc = y / f;
        for (int64_t x = 0; x < W; ++x) {
          const int64_t c = (b * Hc + yc) * Wc + x / f;
          const scalar_t s = pool_grid_share<scalar_t>(v[c], H, W, f, y, x);
          out[2 * (r * W + x)] = g[2 * c] * s;
          out[2 * (r * W + x) + 1] = g[2 * c + 1] * s;
        }
      }
    });
  });
  return grad;
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, CPU, m) {
  using namespace mvcnet::ops::detail;  // the kernels above
  m.impl("pool_grid", &CpuRoute<&pool_grid_cpu, &mvcnet::ops::composite::pool_grid>::call);
  m.impl("_pool_grid_backward",
         &CpuRoute<&pool_grid_backward_cpu, &mvcnet::ops::composite::pool_grid_backward>::call);
}
