#include <ATen/Parallel.h>
#include <torch/library.h>

#include "../composite/composite.h"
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
        const int64_t y1 = std::min(H, (yc + 1) * f), x1 = std::min(W, (xc + 1) * f);
        bool all_valid = true;
        scalar_t sx = 0, sy = 0;
        for (int64_t y = yc * f; y < y1 && all_valid; ++y)
          for (int64_t x = xc * f; x < x1; ++x) {
            const int64_t p = (b * H + y) * W + x;
            if (!v[p]) {
              all_valid = false;
              break;
            }
            sx += g[2 * p];
            sy += g[2 * p + 1];
          }
        const scalar_t n = scalar_t((y1 - yc * f) * (x1 - xc * f));
        ov[i] = all_valid;
        og[2 * i] = all_valid ? sx / n : scalar_t(kInvalidGrid);
        og[2 * i + 1] = all_valid ? sy / n : scalar_t(kInvalidGrid);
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
        const int64_t bh = std::min(H, (yc + 1) * f) - yc * f;
        for (int64_t x = 0; x < W; ++x) {
          const int64_t xc = x / f, bw = std::min(W, (xc + 1) * f) - xc * f;
          const int64_t c = (b * Hc + yc) * Wc + xc;
          const scalar_t s = v[c] ? scalar_t(1) / scalar_t(bh * bw) : scalar_t(0);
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
