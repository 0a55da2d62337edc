#include <ATen/Parallel.h>
#include <torch/library.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <vector>

#include "../checks.h"
#include "../composite/composite.h"
#include "../view_max_pool.h"
#include "huge_pages.h"
#include "mvcnet_cpu/cpu_features.h"
#include "route.h"
#include "simd_avx2.h"

namespace mvcnet::ops::detail {
namespace {

constexpr int64_t kChunk = 2048;  // pixels of one plane processed together

template <typename scalar_t>
void view_max_chunk(const scalar_t* fv, int64_t view_stride, const bool* mv, int64_t mask_stride,
                    int64_t V, int64_t n, scalar_t* best, int64_t* arg) {
  int64_t k = 0;
  if constexpr (std::is_same_v<scalar_t, float>) {
    if (cpu::simd_enabled()) k = avx2::view_max(fv, view_stride, mv, mask_stride, V, n, best, arg);
  }
  for (; k < n; ++k) {
    scalar_t top = 0;
    int64_t win = -1;
    for (int64_t v = 0; v < V; ++v) {
      const scalar_t x = fv[v * view_stride + k];
      // First valid view, a larger value, or the first NaN (propagated as in torch.max).
      if (mv[v * mask_stride + k] && (win < 0 || x > top || (std::isnan(x) && !std::isnan(top))))
        top = x, win = v;
    }
    best[k] = top;
    arg[k] = win;
  }
}

template <typename scalar_t>
void view_max_backward_range(const scalar_t* g, const int64_t* idx, int64_t n, int64_t V,
                             int64_t stride, scalar_t* out) {
  int64_t i = 0;
  if constexpr (std::is_same_v<scalar_t, float>) {
    if (cpu::simd_enabled()) i = avx2::view_max_backward(g, idx, n, V, stride, out);
  }
  for (; i < n; ++i)
    for (int64_t v = 0; v < V; ++v) out[v * stride + i] = idx[i] == v ? g[i] : scalar_t(0);
}

// Channels-last views: one task per chunk of pixels; per pixel, one mask byte per view
// decides for all its channels, which are contiguous (AVX2 over 8 channels at a time,
// the rest here, with the rule of view_max_chunk).
template <typename scalar_t>
void view_max_channels_last(const scalar_t* f, const bool* m, int64_t V, int64_t B, int64_t C,
                            int64_t HW, scalar_t* out, int64_t* idx) {
  const int64_t pixels = std::max<int64_t>(1, kChunk / C);
  const int64_t chunks = (HW + pixels - 1) / pixels;
  at::parallel_for(0, B * chunks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t job = begin; job < end; ++job) {
      const int64_t b = job / chunks, p0 = (job % chunks) * pixels;
      const int64_t np = std::min(pixels, HW - p0);
      const int64_t e = (b * HW + p0) * C;  // the chunk's first element, view 0
      const scalar_t* fv = f + e;
      const bool* mv = m + b * HW + p0;  // view v is v * B * HW further
      int64_t c_done = 0;
      if constexpr (std::is_same_v<scalar_t, float>) {
        if (cpu::simd_enabled())
          c_done = avx2::view_max_pixels(fv, B * C * HW, mv, B * HW, V, np, C, out + e, idx + e);
      }
      for (int64_t k = 0; k < np; ++k)
        for (int64_t c = c_done; c < C; ++c) {
          scalar_t top = 0;
          int64_t win = -1;
          for (int64_t v = 0; v < V; ++v) {
            const scalar_t x = fv[v * B * C * HW + k * C + c];
            if (mv[v * B * HW + k] && (win < 0 || x > top || (std::isnan(x) && !std::isnan(top))))
              top = x, win = v;
          }
          out[e + k * C + c] = top;
          idx[e + k * C + c] = win;
        }
    }
  });
}

std::tuple<at::Tensor, at::Tensor> view_max_pool_cpu(const at::Tensor& feats_in,
                                                     const at::Tensor& valid_in) {
  check_view_max_pool_args(feats_in, valid_in);
  const bool nhwc = views_channels_last(feats_in);
  auto feats = nhwc ? feats_in : feats_in.contiguous();
  auto valid = valid_in.contiguous();
  const int64_t V = feats.size(0), B = feats.size(1), C = feats.size(2);
  const int64_t HW = feats.size(3) * feats.size(4);
  const auto format = nhwc ? at::MemoryFormat::ChannelsLast : at::MemoryFormat::Contiguous;
  auto pooled =
      at::empty({B, C, feats.size(3), feats.size(4)}, feats.options().memory_format(format));
  auto index = at::empty(pooled.sizes(), feats.options().dtype(at::kLong).memory_format(format));
  if (pooled.numel() == 0) return {pooled, index};
  if (V == 0) {  // no views: feats has no data (its pointer may be null), nothing is valid
    pooled.zero_();
    index.fill_(-1);
    return {pooled, index};
  }
  advise_huge_pages(pooled);
  advise_huge_pages(index);
  AT_DISPATCH_FLOATING_TYPES(feats.scalar_type(), "view_max_pool_cpu", [&] {
    const scalar_t* f = feats.data_ptr<scalar_t>();
    const bool* m = valid.data_ptr<bool>();
    scalar_t* out = pooled.data_ptr<scalar_t>();
    int64_t* idx = index.data_ptr<int64_t>();
    if (nhwc) return view_max_channels_last(f, m, V, B, C, HW, out, idx);
    const int64_t chunks = (HW + kChunk - 1) / kChunk;
    at::parallel_for(0, B * C * chunks, 1, [&](int64_t begin, int64_t end) {
      for (int64_t job = begin; job < end; ++job) {
        const int64_t plane = job / chunks, p0 = (job % chunks) * kChunk;
        const int64_t b = plane / C, n = std::min(kChunk, HW - p0);
        scalar_t* best = out + plane * HW + p0;
        int64_t* arg = idx + plane * HW + p0;
        const scalar_t* fv = f + plane * HW + p0;  // view v is v * B * C * HW further
        const bool* mv = m + b * HW + p0;          // view v is v * B * HW further
        view_max_chunk(fv, B * C * HW, mv, B * HW, V, n, best, arg);
      }
    });
  });
  return {pooled, index};
}

at::Tensor view_max_pool_backward_cpu(const at::Tensor& grad_in, const at::Tensor& index_in,
                                      int64_t V) {
  check_view_max_pool_backward_args(grad_in, index_in, V);
  // Elementwise over memory: grad_pooled, view_index and each view of the result share
  // one layout, the index's (channels-last where the forward pass's views were).
  const bool nhwc = index_in.dim() == 4 && !index_in.is_contiguous() &&
                    index_in.is_contiguous(at::MemoryFormat::ChannelsLast);
  const auto format = nhwc ? at::MemoryFormat::ChannelsLast : at::MemoryFormat::Contiguous;
  auto g = grad_in.contiguous(format);
  auto index = index_in.contiguous(format);
  const auto& z = g.sizes();
  auto grad = nhwc ? at::empty({V, z[0], z[2], z[3], z[1]}, g.options()).permute({0, 1, 4, 2, 3})
                   : at::empty({V, z[0], z[1], z[2], z[3]}, g.options());
  if (grad.numel() == 0) return grad;
  advise_huge_pages(grad);
  const int64_t N = g.numel();
  AT_DISPATCH_FLOATING_TYPES(g.scalar_type(), "view_max_pool_backward_cpu", [&] {
    const scalar_t* gp = g.data_ptr<scalar_t>();
    const int64_t* ip = index.data_ptr<int64_t>();
    scalar_t* out = grad.data_ptr<scalar_t>();
    at::parallel_for(0, N, 4096, [&](int64_t begin, int64_t end) {
      view_max_backward_range(gp + begin, ip + begin, end - begin, V, N, out + begin);
    });
  });
  return grad;
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, CPU, m) {
  using namespace mvcnet::ops::detail;  // the kernels above
  m.impl("view_max_pool",
         &CpuRoute<&view_max_pool_cpu, &mvcnet::ops::composite::view_max_pool>::call);
  m.impl("_view_max_pool_backward",
         &CpuRoute<&view_max_pool_backward_cpu,
                   &mvcnet::ops::composite::view_max_pool_backward>::call);
}
