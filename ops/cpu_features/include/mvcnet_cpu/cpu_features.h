// Which CPU code paths the project's kernels use (the ops' warping and view pooling,
// the odometry's normal equations). The float32 kernels have AVX2 + FMA versions chosen
// at run time; MVCNET_OPS_SIMD=0 in the environment, or set_simd_enabled(false), forces
// the portable ones (tests compare both). A library of its own, below the ops and the
// pose module, so that neither has to link the other for this one switch.
#pragma once

namespace mvcnet::cpu {

bool simd_available();
bool simd_enabled();
void set_simd_enabled(bool enabled);  // ignored (stays off) where AVX2 + FMA are missing

}  // namespace mvcnet::cpu
