#include "mvcnet/dist/environment.h"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

namespace mvcnet::dist {
namespace {

const char* variable(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? v : nullptr;
}

int64_t integer(const char* name, int64_t fallback, int64_t lo, int64_t hi) {
  const char* v = variable(name);
  if (!v) return fallback;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v, &end, 10);
  if (errno || *end || x < lo || x > hi)
    throw std::invalid_argument(std::string(name) + "='" + v + "': expected an integer in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}

}  // namespace

Environment read_environment() {
  Environment e;
  if (variable("RANK") && !variable("WORLD_SIZE"))
    throw std::invalid_argument(
        "RANK is set but WORLD_SIZE is not (the torchrun contract needs "
        "both)");
  e.world_size = integer("WORLD_SIZE", 1, 1, 1 << 20);
  e.rank = integer("RANK", 0, 0, e.world_size - 1);
  if (e.world_size > 1 && !variable("RANK"))
    throw std::invalid_argument("WORLD_SIZE=" + std::to_string(e.world_size) +
                                " but RANK is not set");
  e.local_world_size = integer("LOCAL_WORLD_SIZE", 1, 1, e.world_size);
  e.local_rank = integer("LOCAL_RANK", 0, 0, e.local_world_size - 1);
  if (const char* a = variable("MASTER_ADDR")) e.master_addr = a;
  e.master_port = int(integer("MASTER_PORT", e.master_port, 1, 65535));
  if (const char* s = variable("TORCHELASTIC_USE_AGENT_STORE"))
    e.agent_store = std::string(s) == "True" || std::string(s) == "true" || std::string(s) == "1";
  return e;
}

int threads_per_process(int requested, const Environment& env) {
  if (requested > 0) return requested;
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, cores / int(env.local_world_size));
}

}  // namespace mvcnet::dist
