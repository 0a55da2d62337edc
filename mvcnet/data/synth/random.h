// A small deterministic generator: the same seed gives the same numbers everywhere
// (std::*_distribution may differ between standard libraries).
#pragma once

#include <cmath>
#include <cstdint>

namespace mvcnet::data::synth {

inline uint64_t mix64(uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Uniform in [0, 1) from a 64-bit key: for per-pixel noise without shared state.
inline double hash_uniform(uint64_t key) {
  return double(mix64(key) >> 11) * (1.0 / 9007199254740992.0);
}

// Approximately standard normal (Irwin-Hall: four 16-bit uniforms of one hash), cheap
// enough for per-pixel sensor noise.
inline double hash_normal(uint64_t key) {
  const uint64_t h = mix64(key);
  const double sum = double(h & 0xffff) + double((h >> 16) & 0xffff) + double((h >> 32) & 0xffff) +
                     double(h >> 48);
  return (sum / 65535.0 - 2.0) * 1.7320508075688772;  // mean 2, variance 4/12
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  double uniform() { return hash_uniform(state_++); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int integer(int lo, int hi) {
    return lo + int(uniform() * (hi - lo + 1)) % (hi - lo + 1);
  }  // [lo, hi]
  bool chance(double p) { return uniform() < p; }

 private:
  uint64_t state_;
};

}  // namespace mvcnet::data::synth
