// AVX2 versions of the float32 view max-pooling loops. (Bilinear warping stays scalar:
// hardware gathers were slower than scalar loads on the machines we measured.) Defined in
// simd_avx2.cpp with per-function target attributes, so nothing else in the library needs AVX2;
// callers check mvcnet::cpu::simd_enabled() first.
#pragma once

#include <cstdint>

namespace mvcnet::ops::detail::avx2 {

// One chunk of view max-pooling: feats[v] points at view v's n values, valid[v] at its
// n mask bytes (views are `view_stride` floats / `mask_stride` bytes apart).
// Each returns how many leading elements it handled (a multiple of 8); the caller's
// portable loop does the rest.
int64_t view_max(const float* feats, int64_t view_stride, const bool* valid, int64_t mask_stride,
                 int64_t views, int64_t n, float* pooled, int64_t* index);

// Channels-last view max-pooling of `pixels` pixels of C channels each (pixel-major):
// view v's pixel k at feats + v * view_stride + k * C, its mask byte at
// valid[v * mask_stride + k]. Handles channels [0, C / 8 * 8) of every pixel and returns
// that count; the caller's portable loop does the remaining channels.
int64_t view_max_pixels(const float* feats, int64_t view_stride, const bool* valid,
                        int64_t mask_stride, int64_t views, int64_t pixels, int64_t C,
                        float* pooled, int64_t* index);

// grad_feats[v * stride + i] = index[i] == v ? grad[i] : 0 for i in [0, n).
int64_t view_max_backward(const float* grad, const int64_t* index, int64_t n, int64_t views,
                          int64_t stride, float* grad_feats);

}  // namespace mvcnet::ops::detail::avx2
