// Which CPU code paths the kernels use. The float32 kernels have AVX2 versions chosen
// at run time; setting MVCNET_OPS_SIMD=0 in the environment, or calling
// set_cpu_simd_enabled(false), forces the portable ones (tests compare both).
#pragma once

namespace mvcnet::ops {

bool cpu_simd_available();
bool cpu_simd_enabled();
void set_cpu_simd_enabled(bool enabled);  // ignored (stays off) where AVX2 is missing

}  // namespace mvcnet::ops
