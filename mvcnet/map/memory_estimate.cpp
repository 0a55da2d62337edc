#include "mvcnet/map/memory_estimate.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "mvcnet/map/semantic_volume.h"

namespace mvcnet::map {
namespace {

int64_t read_number(const std::string& path) {
  std::ifstream in(path);
  std::string text;
  if (!(in >> text) || text == "max") return -1;
  try {
    return std::stoll(text);
  } catch (const std::exception&) {
    return -1;
  }
}

}  // namespace

MemoryEstimate estimate_map_memory(const std::vector<DepthView>& views,
                                   const VolumeOptions& options, int classes, int64_t stop_above) {
  std::vector<MapView> map_views;
  for (const auto& v : views) map_views.push_back({v.depth, v.camera, v.T_world_camera});
  const auto s = SemanticVolume::predict_statistics(map_views, options, classes, stop_above);
  return {s.label_blocks, s.tsdf_units, s.label_bytes + s.tsdf_bytes};
}

int64_t available_memory_bytes(std::string* source) {
  int64_t best = std::numeric_limits<int64_t>::max();
  std::string why = "no limit found";
  auto consider = [&](int64_t bytes, const std::string& name) {
    if (bytes >= 0 && bytes < best) best = bytes, why = name;
  };
  {
    std::ifstream in("/proc/meminfo");
    std::string key;
    int64_t kb = 0;
    std::string unit;
    while (in >> key >> kb >> unit)
      if (key == "MemAvailable:") consider(kb * 1024, "MemAvailable in /proc/meminfo");
  }
  // cgroup v2, then v1.
  const int64_t max2 = read_number("/sys/fs/cgroup/memory.max");
  if (max2 >= 0)
    consider(max2 - std::max<int64_t>(0, read_number("/sys/fs/cgroup/memory.current")),
             "the cgroup's memory.max");
  const int64_t max1 = read_number("/sys/fs/cgroup/memory/memory.limit_in_bytes");
  if (max1 >= 0 && max1 < (int64_t(1) << 60))
    consider(
        max1 - std::max<int64_t>(0, read_number("/sys/fs/cgroup/memory/memory.usage_in_bytes")),
        "the cgroup's memory.limit_in_bytes");
  rlimit as{};
  if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) {
    std::ifstream statm("/proc/self/statm");
    int64_t pages = 0;
    statm >> pages;
    consider(int64_t(as.rlim_cur) - pages * int64_t(sysconf(_SC_PAGESIZE)),
             "the address-space limit (ulimit -v)");
  }
  if (source) *source = why;
  return std::max<int64_t>(0, best);
}

}  // namespace mvcnet::map
