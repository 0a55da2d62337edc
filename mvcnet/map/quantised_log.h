// Class log-probabilities as 16-bit integers: what the map's voxels accumulate. A step of
// 2^-9 nats and a range down to -64 nats (int16's), the log looked up from the float's
// top 20 bits (exponent and 11 mantissa bits) instead of computed.
//
// Error bound (tested in tests/map/volume_test.cpp): one looked-up value differs from
// log(max(p, floor)) by at most kLookupError = 2^-12 (the bin's relative width 2^-11,
// halved: the table holds each bin's centre) plus half a step, so after n views a voxel's
// quantised log-ratio between two classes differs from float64 accumulation by at most
// 2 n (kStep / 2 + kLookupError) nats (0.0029 per view) as long as neither reaches the
// range's floor; a class clamped there is at least e^-64 less likely than the best.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace mvcnet::map {

class QuantisedLog {
 public:
  static constexpr double kStep = 1.0 / 512;          // nats per unit
  static constexpr int32_t kMin = -32768;             // -64 nats: int16's range
  static constexpr double kLookupError = 1.0 / 4096;  // of the table, nats
  static constexpr double kErrorPerView = kStep / 2 + kLookupError;
  // Probabilities are clamped to at least `floor` (map.probability_floor; a floor below
  // e^-64 acts as e^-64) and at most 1.
  explicit QuantisedLog(double floor);
  int16_t operator()(float p) const {  // p must be finite (checked by the caller)
    uint32_t bits;
    const float clamped = std::clamp(p, float(floor_), 1.0f);
    std::memcpy(&bits, &clamped, sizeof bits);
    return table_[std::clamp(bits >> kDroppedBits, first_bin_, last_bin_) - first_bin_];
  }
  double floor() const { return floor_; }

 private:
  static constexpr int kDroppedBits = 12;  // the bins: a float's bits without these
  std::vector<int16_t> table_;
  uint32_t first_bin_ = 0, last_bin_ = 0;
  double floor_;
};

}  // namespace mvcnet::map
