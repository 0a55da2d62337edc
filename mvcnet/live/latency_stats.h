// Latency percentiles in fixed memory: a histogram of log-spaced bins (1 % wide, from
// 1 microsecond to 10^6 seconds), so a stream of any length costs the same few kilobytes.
// A percentile is its bin's upper edge (at most 1 % above the sample), the maximum exact.
#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

#include "mvcnet/io/json.h"

namespace mvcnet::live {

class LatencyStats {
 public:
  LatencyStats();
  void add(double ms);  // thread-safe
  int64_t count() const;
  // q in [0, 1]: the smallest bin edge at or above a share q of the samples (0 when empty).
  double percentile(double q) const;
  double max() const;
  double mean() const;
  // {"count", "p50_ms", "p95_ms", "max_ms", "mean_ms"}
  io::Json json() const;

 private:
  double edge(size_t bin) const;
  mutable std::mutex mutex_;
  std::vector<int64_t> bins_;
  int64_t count_ = 0;
  double max_ = 0, sum_ = 0;
};

}  // namespace mvcnet::live
