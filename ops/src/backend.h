// Which devices have kernels in this build, and where the ops check devices.
//
// Each op checks the devices of its arguments in one place: check_<op>_devices (beside
// check_<op>_args in src/<op>.cpp: the arguments on one device, and that device one
// with kernels here), called only by the op's autograd kernel in src/autograd/, before
// it redispatches. Those kernels are registered on the Autograd alias key, which every
// call passes whatever its devices, so a tensor on a device without kernels gets an
// error naming the op and the argument instead of the dispatcher's generic "could not
// run". (The _backward ops have no autograd kernel: autograd calls them with tensors
// whose devices the forward checked.) The backend kernels check shapes and dtypes
// (check_<op>_args) but not devices: the dispatcher enters a backend's kernel only
// for the highest-priority device among the arguments, so a CPU kernel only ever sees
// CPU tensors. Calls that skip autograd (c10::InferenceMode) skip check_<op>_devices
// too: a device without kernels then gets the dispatcher's own error, and a GPU kernel
// would be handed any CPU tensor that comes with a GPU one.
//
// Adding a backend (CUDA, say) is adding
// - a folder src/<backend>/ (src/cuda/) of kernels registered with
//   TORCH_LIBRARY_IMPL(mvcnet, <dispatch key>, m) (CUDA) for every op, _backward ops
//   included, that call check_<op>_args and compute with the per-pixel math of
//   src/math/, which is shared with the CPU kernels and callable from device code;
// - its sources in the glob of ops/CMakeLists.txt;
// - one line in check_backend below that accepts its device.
#pragma once

#include "checks.h"

namespace mvcnet::ops::detail {

inline void check_backend(const char* op, const char* name, const at::Tensor& t) {
  check_cpu(op, name, t);
}

}  // namespace mvcnet::ops::detail
