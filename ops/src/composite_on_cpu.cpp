#include "mvcnet_ops/composite_on_cpu.h"

#include <atomic>
#include <cstdlib>
#include <cstring>

namespace mvcnet::ops {
namespace {

std::atomic<bool>& flag() {
  static std::atomic<bool> on{[] {
    const char* env = std::getenv("MVCNET_OPS_COMPOSITE");
    return env && std::strcmp(env, "1") == 0;
  }()};
  return on;
}

}  // namespace

bool composite_on_cpu() { return flag().load(std::memory_order_relaxed); }
void set_composite_on_cpu(bool on) { flag() = on; }

}  // namespace mvcnet::ops
