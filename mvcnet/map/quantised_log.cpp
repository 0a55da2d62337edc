#include "mvcnet/map/quantised_log.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace mvcnet::map {
namespace {

uint32_t bits_of(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}
float float_of(uint32_t b) {
  float x;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

}  // namespace

QuantisedLog::QuantisedLog(double floor) : floor_(std::max(floor, std::exp(kMin * kStep))) {
  first_bin_ = bits_of(float(floor_)) >> kDroppedBits;
  last_bin_ = bits_of(1.0f) >> kDroppedBits;
  table_.resize(last_bin_ - first_bin_ + 1);
  for (uint32_t bin = first_bin_; bin <= last_bin_; ++bin) {
    // The bin's centre (1.0 is a bin of its own: its lowest value).
    const double centre =
        bin == last_bin_ ? 1.0 : float_of((bin << kDroppedBits) | (1u << (kDroppedBits - 1)));
    const double q = std::round(std::log(std::max(centre, floor_)) / kStep);
    table_[bin - first_bin_] = int16_t(std::clamp(q, double(kMin), 0.0));
  }
}

}  // namespace mvcnet::map
