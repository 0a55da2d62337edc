#include "mvcnet/dist/replica_check.h"

#include <ATen/ATen.h>

#include <cstring>
#include <sstream>
#include <stdexcept>

namespace mvcnet::dist {
namespace {

// SplitMix64's finaliser (Steele, Lea, Flood 2014) folded over 8-byte words.
uint64_t mix(uint64_t h, uint64_t word) {
  uint64_t z = h ^ (word + 0x9E3779B97F4A7C15ULL + (h << 6) + (h >> 2));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace

uint64_t digest(const torch::Tensor& t) {
  const auto c = t.detach().cpu().contiguous();
  uint64_t h = mix(uint64_t(c.scalar_type()), uint64_t(c.dim()));
  for (int64_t s : c.sizes()) h = mix(h, uint64_t(s));
  const auto* p = static_cast<const unsigned char*>(c.data_ptr());
  const size_t n = size_t(c.numel()) * c.element_size();
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = mix(h, w);
  }
  uint64_t tail = 0;
  if (n > i) std::memcpy(&tail, p + i, n - i);
  return mix(h, tail ^ (uint64_t(n - i) << 56));
}

void check_replicas_identical(World& world,
                              const std::vector<std::pair<std::string, torch::Tensor>>& named,
                              const std::string& what) {
  if (world.size() == 1) return;
  std::ostringstream mine;
  for (const auto& [name, t] : named) mine << digest(t) << ' ';
  const auto all = world.all_gather(mine.str());
  for (size_t r = 1; r < all.size(); ++r) {
    if (all[r] == all[0]) continue;
    std::istringstream a(all[0]), b(all[r]);
    size_t k = 0;
    for (uint64_t x, y; a >> x && b >> y; ++k)
      if (x != y) break;
    const std::string tensor = k < named.size() ? named[k].first : "(count differs)";
    throw std::runtime_error("rank " + std::to_string(world.rank()) + ": " + what +
                             ": the replicas differ: rank " + std::to_string(r) + "'s tensor '" +
                             tensor + "' is not bit-identical to rank 0's");
  }
}

}  // namespace mvcnet::dist
