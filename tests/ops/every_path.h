// Runs a test body on every path a CPU tensor can take: the AVX2 kernels, the portable
// kernels, the composite implementation.
#pragma once

#include <gtest/gtest.h>

#include <type_traits>

#include "mvcnet_cpu/cpu_features.h"
#include "mvcnet_ops/composite_on_cpu.h"

namespace mvcnet::test {

enum class OpsPath { simd, portable, composite };

// f(OpsPath) once per path, with that path selected.
template <class F>
void on_every_path(F f) {
  const bool simd = cpu::simd_enabled();
  for (const OpsPath path : {OpsPath::simd, OpsPath::portable, OpsPath::composite}) {
    SCOPED_TRACE(path == OpsPath::simd       ? "simd"
                 : path == OpsPath::portable ? "portable"
                                             : "composite");
    cpu::set_simd_enabled(path == OpsPath::simd && cpu::simd_available());
    ops::set_composite_on_cpu(path == OpsPath::composite);
    if constexpr (std::is_invocable_v<F, OpsPath>)
      f(path);
    else
      f();
  }
  ops::set_composite_on_cpu(false);
  cpu::set_simd_enabled(simd);
}

}  // namespace mvcnet::test
