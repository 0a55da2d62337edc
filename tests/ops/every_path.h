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

// The suite runs twice (tests/ops/CMakeLists.txt): as it is, and with the composite
// switch on from the start (MVCNET_OPS_COMPOSITE=1), which sends every test that leaves
// the path alone down the composite path. A test that sets the path itself (on_every_path,
// kernel_and_composite, or the SIMD switch, which is moot on the composite path) would
// only repeat the first run there, or compare the composite path with itself: it skips.
// The second run's ctest registration leaves those tests out by name
// (MVCNET_OPS_PATH_CHOOSING_TESTS there): keep both lists in step.
#define MVCNET_SKIP_UNDER_COMPOSITE_SWITCH()                                           \
  do {                                                                                 \
    if (::mvcnet::ops::composite_on_cpu())                                             \
      GTEST_SKIP() << "chooses its paths itself: under the composite switch it would " \
                      "only repeat the default run";                                   \
  } while (false)

}  // namespace mvcnet::test
