// Which tensors the ops run on, and where they check devices.
//
// Every op has two implementations: the CPU kernels in src/cpu/ (registered for the CPU
// key) and the composite one in src/composite/ (stock ATen operations, registered under
// CompositeExplicitAutograd, so every other backend the dispatcher knows runs it:
// CUDA, HIP, MPS, XPU, meta, ...). CPU tensors take the composite path too when
// mvcnet_ops/composite_on_cpu.h says so (src/cpu/route.h). So any dense tensor on any
// device has an implementation; check_backend refuses the rest (sparse and other
// non-strided layouts), naming the op and the argument.
//
// Each op checks the devices of its arguments in one place, check_<op>_devices (beside
// check_<op>_args in src/<op>.cpp): all arguments on one device, a dense one. Its
// autograd kernel in src/autograd/ calls it before it redispatches (the Autograd alias
// key sees every call), and so does every composite function, because InferenceMode
// calls skip the autograd kernels. A CPU kernel needs no device check: the dispatcher
// picks the highest-priority backend among the arguments, so a call that mixes the CPU
// with any other device lands in the composite implementation, which reports it.
//
// Adding a backend with its own kernels (hand-written CUDA, say) is adding
// - a folder src/<backend>/ (src/cuda/) of kernels registered with
//   TORCH_LIBRARY_IMPL(mvcnet, <dispatch key>, m) (CUDA) for every op, _backward ops
//   included, that call check_<op>_args and compute with the per-pixel math of
//   src/math/, which is shared with the CPU kernels and callable from device code;
// - its sources in the glob of ops/CMakeLists.txt;
// - a comparison against the composite path in tests/ops/composite_test.cpp.
#pragma once

#include "checks.h"

namespace mvcnet::ops::detail {

inline void check_backend(const char* op, const char* name, const at::Tensor& t) {
  TORCH_CHECK(t.layout() == at::kStrided, op, ": argument '", name,
              "' must be a dense (strided) tensor, got layout ", t.layout(),
              " (the ops are implemented for dense tensors on any device)");
}

}  // namespace mvcnet::ops::detail
