// The function registered for the CPU key: the CPU kernel, or the composite
// implementation when mvcnet_ops/composite_on_cpu.h says so. Both have the op's exact
// signature, so the router is a function pointer the dispatcher can take.
#pragma once

#include "mvcnet_ops/composite_on_cpu.h"

namespace mvcnet::ops::detail {

template <auto Kernel, auto Composite>
struct CpuRoute;

template <typename R, typename... Args, R (*Kernel)(Args...), R (*Composite)(Args...)>
struct CpuRoute<Kernel, Composite> {
  static R call(Args... args) { return composite_on_cpu() ? Composite(args...) : Kernel(args...); }
};

}  // namespace mvcnet::ops::detail
