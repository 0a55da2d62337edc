#include "mvcnet_cpu/cpu_features.h"

#include <atomic>
#include <cstdlib>
#include <cstring>

namespace mvcnet::cpu {
namespace {

bool detect() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }

std::atomic<bool>& enabled_flag() {
  static std::atomic<bool> flag{[] {
    const char* env = std::getenv("MVCNET_OPS_SIMD");
    return detect() && !(env && std::strcmp(env, "0") == 0);
  }()};
  return flag;
}

}  // namespace

bool simd_available() { return detect(); }
bool simd_enabled() { return enabled_flag().load(std::memory_order_relaxed); }
void set_simd_enabled(bool enabled) { enabled_flag() = enabled && detect(); }

}  // namespace mvcnet::cpu
