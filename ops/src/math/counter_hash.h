// The random draw of stochastic_label_pool: counter-based, so the draw of a block
// depends on (seed, block index) only, whatever thread, device or order computes it.
#pragma once

#include <cstdint>

#include "host_device.h"

namespace mvcnet::ops::detail {

// The SplitMix64 finaliser: a bijection of 64-bit words whose outputs for consecutive
// inputs look independent and uniform.
MVCNET_HOST_DEVICE inline uint64_t splitmix64(uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// floor(r * n / 2^64): maps a uniform 64-bit draw r onto [0, n) (multiply-shift).
MVCNET_HOST_DEVICE inline uint64_t uniform_below(uint64_t r, uint64_t n) {
#ifdef __CUDA_ARCH__
  return __umul64hi(r, n);
#else
  __extension__ using uint128 = unsigned __int128;
  return static_cast<uint64_t>((static_cast<uint128>(r) * n) >> 64);
#endif
}

}  // namespace mvcnet::ops::detail
