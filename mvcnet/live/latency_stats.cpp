#include "mvcnet/live/latency_stats.h"

#include <algorithm>
#include <cmath>

namespace mvcnet::live {
namespace {
constexpr double kFirstEdgeMs = 1e-3;  // 1 microsecond
constexpr double kRatio = 1.01;        // each bin 1 % wider than the last
constexpr double kLastEdgeMs = 1e9;    // 10^6 seconds
const size_t kBins = size_t(std::ceil(std::log(kLastEdgeMs / kFirstEdgeMs) / std::log(kRatio))) + 1;
}  // namespace

LatencyStats::LatencyStats() : bins_(kBins, 0) {}

double LatencyStats::edge(size_t bin) const { return kFirstEdgeMs * std::pow(kRatio, double(bin)); }

void LatencyStats::add(double ms) {
  ms = std::max(0.0, ms);
  size_t bin = 0;
  if (ms > kFirstEdgeMs)
    bin = std::min(kBins - 1, size_t(std::ceil(std::log(ms / kFirstEdgeMs) / std::log(kRatio))));
  // The rounding of the logarithm: the bin whose upper edge is the first at or above ms.
  while (bin + 1 < kBins && edge(bin) < ms) ++bin;
  while (bin > 0 && edge(bin - 1) >= ms) --bin;
  std::lock_guard<std::mutex> lock(mutex_);
  ++bins_[bin];
  ++count_;
  sum_ += ms;
  max_ = std::max(max_, ms);
}

int64_t LatencyStats::count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return count_;
}

double LatencyStats::percentile(double q) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (count_ == 0) return 0;
  const int64_t rank = std::max<int64_t>(1, int64_t(std::ceil(std::clamp(q, 0.0, 1.0) * count_)));
  int64_t seen = 0;
  for (size_t b = 0; b < kBins; ++b) {
    seen += bins_[b];
    if (seen >= rank) return std::min(edge(b), max_);
  }
  return max_;
}

double LatencyStats::max() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return max_;
}

double LatencyStats::mean() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return count_ ? sum_ / double(count_) : 0;
}

io::Json LatencyStats::json() const {
  return io::Json::object()
      .set("count", count())
      .set("p50_ms", percentile(0.5))
      .set("p95_ms", percentile(0.95))
      .set("max_ms", max())
      .set("mean_ms", mean());
}

}  // namespace mvcnet::live
