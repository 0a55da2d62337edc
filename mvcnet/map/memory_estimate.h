// What a map will need before it is built: the voxel size is a cube law (halving it
// multiplies the memory by up to 8), and a map that cannot fit used to be found out by
// std::bad_alloc, or by minutes without progress.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/map/map_options.h"

namespace mvcnet::map {

struct DepthView {
  cv::Mat depth;  // CV_32F metres, 0 = missing
  geometry::Pinhole camera;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

struct MemoryEstimate {
  int64_t label_blocks = 0, tsdf_units = 0;  // what integrating the views would allocate
  int64_t bytes = 0;                         // their memory (VolumeStatistics' bytes)
};

// SemanticVolume::predict_statistics over the views: the blocks and units counted by the
// integration's own sampling, without allocating them (equal to the built volume's
// statistics, map_test). Counting stops once `stop_above` bytes are passed.
MemoryEstimate estimate_map_memory(const std::vector<DepthView>& views,
                                   const VolumeOptions& options, int classes,
                                   int64_t stop_above = INT64_MAX);

// The memory this process can still take: the least of MemAvailable (/proc/meminfo),
// the cgroup's limit less its usage, and the address-space limit (ulimit -v) less this
// process's size. Where `source` is given, it names the bound that decided.
int64_t available_memory_bytes(std::string* source = nullptr);

}  // namespace mvcnet::map
