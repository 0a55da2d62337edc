// Which implementation CPU tensors run. Every op has two: the CPU kernels (the default,
// fast) and a composite one written in stock ATen operations, which every other device
// (CUDA, MPS, XPU, meta, ...) runs. Switching CPU tensors to the composite path checks
// the device-generic code on a machine without a GPU: the tests compare the two, and a
// whole training run can use it. Start-up value: on when the environment variable
// MVCNET_OPS_COMPOSITE is 1, off otherwise; the switch holds for the whole process. In a
// build with the CUDA kernels (ops/src/cuda/) it sends CUDA tensors to the composite path
// as well, which is how scripts/gpu_check.sh compares the two there.
#pragma once

namespace mvcnet::ops {

bool composite_on_cpu();
void set_composite_on_cpu(bool on);

}  // namespace mvcnet::ops
