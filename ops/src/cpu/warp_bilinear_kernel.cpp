#include <ATen/Parallel.h>
#include <torch/library.h>

#include <cstring>
#include <memory>
#include <type_traits>
#include <vector>

#include "../checks.h"
#include "../composite/composite.h"
#include "../math/bilinear_taps.h"
#include "../warp_bilinear.h"
#include "huge_pages.h"
#include "mvcnet_cpu/cpu_features.h"
#include "route.h"
#include "warp_bilinear_avx2.h"

namespace mvcnet::ops::detail {
namespace {

constexpr const char* kWarpBilinearOp = "mvcnet::warp_bilinear";

struct Dims {
  int64_t B, C, Hs, Ws, H, W;
  bool channels_last;  // src, out and the gradients NHWC in memory
  int64_t src_plane() const { return Hs * Ws; }
  int64_t out_plane() const { return H * W; }
  int64_t tiles() const { return (out_plane() + kTile - 1) / kTile; }
  // Element strides of a channel and of a pixel within one batch element.
  int64_t channel_stride(int64_t plane) const { return channels_last ? 1 : plane; }
  int64_t pixel_stride() const { return channels_last ? C : 1; }
};

Dims dims_of(const at::Tensor& src, const at::Tensor& grid, bool channels_last) {
  return {src.size(0),  src.size(1),  src.size(2),  src.size(3),
          grid.size(1), grid.size(2), channels_last};
}

// Channels-last sources stay channels-last (no layout copy) where the AVX2 path runs: its
// scratch image is channel-interleaved anyway. The portable path works on NCHW planes.
bool keeps_channels_last(const at::Tensor& src) {
  return src.scalar_type() == at::kFloat && cpu::simd_enabled() && !src.is_contiguous() &&
         src.is_contiguous(at::MemoryFormat::ChannelsLast) &&
         (src.size(2) + 2) * (src.size(3) + 2) < (int64_t(1) << 31);  // as use_simd
}

at::MemoryFormat format_of(bool channels_last) {
  return channels_last ? at::MemoryFormat::ChannelsLast : at::MemoryFormat::Contiguous;
}

// Tap offsets are int32 (what AVX2 gathers take).
void check_index_range(const Dims& d) {
  TORCH_CHECK(d.src_plane() < (int64_t(1) << 31), kWarpBilinearOp, ": argument 'src' has ", d.Hs,
              "x", d.Ws, " pixels per channel; at most 2^31 are supported");
}

// The AVX2 path (float32): taps of every output pixel once, then one task per
// (batch element, channel block), each with its own reusable scratch image.
std::vector<avx2::PaddedTap> padded_taps(const Dims& d, const float* grid, const bool* valid) {
  std::vector<avx2::PaddedTap> taps(d.B * d.out_plane());
  at::parallel_for(0, d.B * d.out_plane(), 4096, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const float ix = unnormalize_coord(grid[2 * i], d.Ws);
      const float iy = unnormalize_coord(grid[2 * i + 1], d.Hs);
      if (!(valid[i] && ix > -1.0f && ix < float(d.Ws) && iy > -1.0f && iy < float(d.Hs))) {
        taps[i] = {-1, 0.0f, 0.0f};
        continue;
      }
      const float fx = std::floor(ix), fy = std::floor(iy);
      const int64_t x0 = static_cast<int64_t>(fx), y0 = static_cast<int64_t>(fy);
      taps[i] = {static_cast<int32_t>((y0 + 1) * (d.Ws + 2) + x0 + 1), ix - fx, iy - fy};
    }
  });
  return taps;
}

template <typename Fn>
void for_each_channel_block(const Dims& d, Fn&& fn) {
  const int64_t blocks = (d.C + avx2::kChannelBlock - 1) / avx2::kChannelBlock;
  at::parallel_for(0, d.B * blocks, 1, [&](int64_t begin, int64_t end) {
    thread_local std::vector<float> scratch;
    scratch.resize(std::max<size_t>(scratch.size(), avx2::scratch_floats(d.Hs, d.Ws)));
    for (int64_t job = begin; job < end; ++job)
      fn(job / blocks, (job % blocks) * avx2::kChannelBlock, scratch.data());
  });
}

bool use_simd(const Dims& d) {
  // The padded scratch offsets are int32 as well.
  return cpu::simd_enabled() && (d.Hs + 2) * (d.Ws + 2) < (int64_t(1) << 31);
}

void forward_avx2(const Dims& d, const float* src, const float* grid, const bool* valid,
                  float* out) {
  const auto taps = padded_taps(d, grid, valid);
  for_each_channel_block(d, [&](int64_t b, int64_t c0, float* scratch) {
    avx2::warp_forward_block(src + b * d.C * d.src_plane(), d.C, c0, d.Hs, d.Ws,
                             taps.data() + b * d.out_plane(), d.out_plane(),
                             out + b * d.C * d.out_plane(), scratch, d.channels_last);
  });
}

void grad_src_avx2(const Dims& d, const float* grad_out, const float* grid, const bool* valid,
                   float* grad_src) {
  const auto taps = padded_taps(d, grid, valid);
  for_each_channel_block(d, [&](int64_t b, int64_t c0, float* scratch) {
    avx2::warp_backward_block(grad_out + b * d.C * d.out_plane(), d.C, c0, d.Hs, d.Ws,
                              taps.data() + b * d.out_plane(), d.out_plane(),
                              grad_src + b * d.C * d.src_plane(), scratch, d.channels_last);
  });
}

template <typename scalar_t>
void forward_impl(const Dims& d, const scalar_t* src, const scalar_t* grid, const bool* valid,
                  scalar_t* out) {
  if constexpr (std::is_same_v<scalar_t, float>) {
    if (use_simd(d)) return forward_avx2(d, src, grid, valid, out);
  }
  at::parallel_for(0, d.B * d.tiles(), 1, [&](int64_t begin, int64_t end) {
    auto taps = std::make_unique<BilinearTaps<scalar_t>>();
    for (int64_t job = begin; job < end; ++job) {
      const int64_t b = job / d.tiles(), p0 = (job % d.tiles()) * kTile;
      const int64_t pix = b * d.out_plane() + p0;
      taps->compute(grid + 2 * pix, valid + pix, std::min(kTile, d.out_plane() - p0), d.Hs, d.Ws);
      for (int64_t c = 0; c < d.C; ++c)
        taps->gather(src + (b * d.C + c) * d.src_plane(), d.Ws,
                     out + (b * d.C + c) * d.out_plane() + p0);
    }
  });
}

// Each task owns whole channel planes of grad_src, so the scatter needs no atomics and
// the plane it writes stays in cache.
template <typename scalar_t>
void grad_src_impl(const Dims& d, const scalar_t* grad_out, const scalar_t* grid, const bool* valid,
                   scalar_t* grad_src) {
  if constexpr (std::is_same_v<scalar_t, float>) {
    if (use_simd(d)) return grad_src_avx2(d, grad_out, grid, valid, grad_src);
  }
  at::parallel_for(0, d.B * d.C, 1, [&](int64_t begin, int64_t end) {
    auto taps = std::make_unique<BilinearTaps<scalar_t>>();
    for (int64_t plane = begin; plane < end;) {
      const int64_t b = plane / d.C, c_begin = plane % d.C;
      const int64_t c_end = std::min(d.C, c_begin + (end - plane));
      std::memset(grad_src + plane * d.src_plane(), 0,
                  sizeof(scalar_t) * (c_end - c_begin) * d.src_plane());
      for (int64_t p0 = 0; p0 < d.out_plane(); p0 += kTile) {
        const int64_t n = std::min(kTile, d.out_plane() - p0);
        const int64_t pix = b * d.out_plane() + p0;
        taps->compute(grid + 2 * pix, valid + pix, n, d.Hs, d.Ws);
        for (int64_t c = c_begin; c < c_end; ++c)
          taps->scatter(grad_out + (b * d.C + c) * d.out_plane() + p0, d.Ws,
                        grad_src + (b * d.C + c) * d.src_plane());
      }
      plane += c_end - c_begin;
    }
  });
}

// d out / d grid, summed over channels. Taps outside the source contribute a value of 0.
template <typename scalar_t>
void grad_grid_impl(const Dims& d, const scalar_t* grad_out, const scalar_t* src,
                    const scalar_t* grid, const bool* valid, scalar_t* grad_grid) {
  const scalar_t sx = scalar_t(d.Ws - 1) / 2, sy = scalar_t(d.Hs - 1) / 2;
  const int64_t cs_src = d.channel_stride(d.src_plane()), cs_out = d.channel_stride(d.out_plane());
  const int64_t ps = d.pixel_stride();
  at::parallel_for(0, d.B * d.out_plane(), 1024, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const int64_t b = i / d.out_plane(), p = i % d.out_plane();
      grad_grid[2 * i] = grad_grid[2 * i + 1] = scalar_t(0);
      if (!valid[i]) continue;
      const scalar_t ix = unnormalize_coord(grid[2 * i], d.Ws);
      const scalar_t iy = unnormalize_coord(grid[2 * i + 1], d.Hs);
      if (!(ix > scalar_t(-1) && ix < scalar_t(d.Ws) && iy > scalar_t(-1) && iy < scalar_t(d.Hs)))
        continue;
      const scalar_t fx = std::floor(ix), fy = std::floor(iy);
      const int64_t x0 = static_cast<int64_t>(fx), y0 = static_cast<int64_t>(fy);
      const scalar_t e = ix - fx, s = iy - fy;
      const bool in_x0 = x0 >= 0, in_x1 = x0 + 1 < d.Ws, in_y0 = y0 >= 0, in_y1 = y0 + 1 < d.Hs;
      scalar_t gx = 0, gy = 0;
      for (int64_t c = 0; c < d.C; ++c) {
        const scalar_t* sp = src + b * d.C * d.src_plane() + c * cs_src;
        const scalar_t g = grad_out[b * d.C * d.out_plane() + c * cs_out + p * ps];
        const scalar_t nw = (in_y0 && in_x0) ? sp[(y0 * d.Ws + x0) * ps] : scalar_t(0);
        const scalar_t ne = (in_y0 && in_x1) ? sp[(y0 * d.Ws + x0 + 1) * ps] : scalar_t(0);
        const scalar_t sw = (in_y1 && in_x0) ? sp[((y0 + 1) * d.Ws + x0) * ps] : scalar_t(0);
        const scalar_t se = (in_y1 && in_x1) ? sp[((y0 + 1) * d.Ws + x0 + 1) * ps] : scalar_t(0);
        gx += g * ((ne - nw) * (1 - s) + (se - sw) * s);
        gy += g * ((sw - nw) * (1 - e) + (se - ne) * e);
      }
      grad_grid[2 * i] = gx * sx;
      grad_grid[2 * i + 1] = gy * sy;
    }
  });
}

at::Tensor warp_bilinear_cpu(const at::Tensor& src_in, const at::Tensor& grid_in,
                             const at::Tensor& valid_in) {
  check_warp_bilinear_args(src_in, grid_in, valid_in);
  const bool nhwc = keeps_channels_last(src_in);
  auto src = src_in.contiguous(format_of(nhwc));
  auto grid = grid_in.contiguous();
  auto valid = valid_in.contiguous();
  const Dims d = dims_of(src, grid, nhwc);
  check_index_range(d);
  // Output in the input's memory format (the portable path converts after the fact).
  const bool wants_nhwc = src_in.suggest_memory_format() == at::MemoryFormat::ChannelsLast;
  auto out = at::empty({d.B, d.C, d.H, d.W}, src.options().memory_format(format_of(nhwc)));
  if (out.numel() == 0) return out.contiguous(format_of(wants_nhwc));
  advise_huge_pages(out);
  AT_DISPATCH_FLOATING_TYPES(src.scalar_type(), "warp_bilinear_cpu", [&] {
    forward_impl<scalar_t>(d, src.data_ptr<scalar_t>(), grid.data_ptr<scalar_t>(),
                           valid.data_ptr<bool>(), out.data_ptr<scalar_t>());
  });
  return out.contiguous(format_of(wants_nhwc));
}

std::tuple<at::Tensor, at::Tensor> warp_bilinear_backward_cpu(const at::Tensor& grad_out_in,
                                                              const at::Tensor& src_in,
                                                              const at::Tensor& grid_in,
                                                              const at::Tensor& valid_in,
                                                              std::array<bool, 2> output_mask) {
  check_warp_bilinear_backward_args(grad_out_in, src_in, grid_in, valid_in);
  const bool nhwc = keeps_channels_last(src_in);
  auto src = src_in.contiguous(format_of(nhwc));
  auto grid = grid_in.contiguous();
  auto valid = valid_in.contiguous();
  const Dims d = dims_of(src, grid, nhwc);
  check_index_range(d);
  auto grad_out = grad_out_in.to(src.scalar_type()).contiguous(format_of(nhwc));
  at::Tensor grad_src, grad_grid;
  AT_DISPATCH_FLOATING_TYPES(src.scalar_type(), "warp_bilinear_backward_cpu", [&] {
    if (output_mask[0]) {
      grad_src = at::empty_like(src, src.options().memory_format(format_of(nhwc)));
      advise_huge_pages(grad_src);
      if (grad_src.numel() > 0 && d.out_plane() > 0)
        grad_src_impl<scalar_t>(d, grad_out.data_ptr<scalar_t>(), grid.data_ptr<scalar_t>(),
                                valid.data_ptr<bool>(), grad_src.data_ptr<scalar_t>());
      else
        grad_src.zero_();
      const bool wants_nhwc = src_in.suggest_memory_format() == at::MemoryFormat::ChannelsLast;
      grad_src = grad_src.contiguous(format_of(wants_nhwc));
    }
    if (output_mask[1]) {
      grad_grid = at::zeros_like(grid);
      if (grad_grid.numel() > 0 && src.numel() > 0)
        grad_grid_impl<scalar_t>(d, grad_out.data_ptr<scalar_t>(), src.data_ptr<scalar_t>(),
                                 grid.data_ptr<scalar_t>(), valid.data_ptr<bool>(),
                                 grad_grid.data_ptr<scalar_t>());
    }
  });
  return {grad_src, grad_grid};
}

}  // namespace
}  // namespace mvcnet::ops::detail

TORCH_LIBRARY_IMPL(mvcnet, CPU, m) {
  using namespace mvcnet::ops::detail;  // the kernels above
  m.impl("warp_bilinear",
         &CpuRoute<&warp_bilinear_cpu, &mvcnet::ops::composite::warp_bilinear>::call);
  m.impl("_warp_bilinear_backward",
         &CpuRoute<&warp_bilinear_backward_cpu,
                   &mvcnet::ops::composite::warp_bilinear_backward>::call);
}
