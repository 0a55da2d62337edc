// AVX2 float32 bilinear warping, vectorised across channels. For each block of
// kChannelBlock channels, the source is transposed into a channel-interleaved image
// with a one-pixel zero border (so taps outside the source read zeros, exactly the
// zeros padding of grid_sampler, and no pixel needs a special case); the warp then
// loads four contiguous channel vectors per output pixel. Outputs and gradients are
// transposed back to NCHW in registers, 8 pixels at a time. Channels-last (NHWC) data is
// channel-interleaved already: its pixels' channel blocks are copied, not transposed.
#pragma once

#include <cstdint>

namespace mvcnet::ops::detail::avx2 {

constexpr int64_t kChannelBlock = 16;

// Per output pixel: top-left tap in the padded source ((y0 + 1) * (Ws + 2) + x0 + 1),
// or -1 where the pixel is invalid or no tap touches the source; and the fractions.
struct PaddedTap {
  int32_t corner;
  float fx, fy;
};

// Floats of scratch space one channel block needs.
inline int64_t scratch_floats(int64_t Hs, int64_t Ws) {
  return (Hs + 2) * (Ws + 2) * kChannelBlock;
}

// out[c][p] for c in [c0, min(C, c0 + kChannelBlock)), all HW output pixels of one batch
// element. src: [C][Hs*Ws] of that batch element, out: [C][HW]; with channels_last,
// src: [Hs*Ws][C] and out: [HW][C].
void warp_forward_block(const float* src, int64_t C, int64_t c0, int64_t Hs, int64_t Ws,
                        const PaddedTap* taps, int64_t HW, float* out, float* scratch,
                        bool channels_last);

// grad_src[c] = transpose of the warp applied to grad_out[c], same channel block and layout.
void warp_backward_block(const float* grad_out, int64_t C, int64_t c0, int64_t Hs, int64_t Ws,
                         const PaddedTap* taps, int64_t HW, float* grad_src, float* scratch,
                         bool channels_last);

}  // namespace mvcnet::ops::detail::avx2
