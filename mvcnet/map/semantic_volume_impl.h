// SemanticVolume's blocks (semantic_volume.cpp integrates into them, volume_file.cpp
// writes and reads them). Not part of the map's public interface.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "mvcnet/map/quantised_log.h"
#include "mvcnet/map/semantic_volume.h"

namespace mvcnet::map {

inline constexpr int kBlockVoxels =
    SemanticVolume::kBlock * SemanticVolume::kBlock * SemanticVolume::kBlock;

// Voxel i of a block is (x, y, z) = (i % 8, i / 8 % 8, i / 64) from its origin. Blocks
// and their labels live in slabs of zero-filled pages (BlockSlabs), so a block is all
// zeros until integrated, and nothing is written twice to make it so.
struct VoxelBlock {
  Eigen::Vector3i index;         // block coordinates: origin = index * kBlock
  float tsdf[kBlockVoxels];      // signed distance / truncation, in [-1, 1]
  float weight[kBlockVoxels];    // views averaged into tsdf (Open3D's rule)
  uint16_t count[kBlockVoxels];  // views that added labels (saturating)
  // [voxel][class]: quantised log p(c | views) less the voxel's best class's (<= 0).
  int16_t* labels;
};

// Memory for blocks, a slab of kSlabBytes at a time, from the system's zero-filled pages,
// as transparent huge pages where the kernel allows (madvise): a new map's first touch of
// its memory is then one page fault per 2 MiB rather than per 4 KiB.
class BlockSlabs {
 public:
  static constexpr size_t kSlabBytes = size_t(2) << 20;  // one huge page
  explicit BlockSlabs(int classes) : classes_(classes) {}
  ~BlockSlabs();
  BlockSlabs(const BlockSlabs&) = delete;
  BlockSlabs& operator=(const BlockSlabs&) = delete;
  VoxelBlock* allocate();  // throws std::bad_alloc
  // Blocks per slab, and the bytes `blocks` blocks take (whole slabs: what statistics
  // report and forecasts count).
  static int64_t slab_blocks(int classes);
  static int64_t bytes_of(int64_t blocks, int classes);

 private:
  int classes_;
  std::vector<void*> slabs_;
  int64_t used_ = 0;  // of the last slab
};

// Block coordinates packed into one 64-bit key, 21 bits each.
inline constexpr int64_t kBlockKeyBias = int64_t(1) << 20;

struct SemanticVolume::Impl {
  std::unordered_map<int64_t, VoxelBlock*> blocks;
  BlockSlabs slabs;
  QuantisedLog log;
  std::vector<int16_t> log_p;      // the view being integrated, [pixel][class] (reused)
  std::vector<int64_t> log_p_row;  // per depth pixel, its row of log_p
  // The camera's ray length per unit depth at each pixel (Open3D's
  // depth-to-camera-distance multiplier), for the camera it was computed for.
  std::vector<float> ray_length;
  std::array<double, 6> ray_camera{};

  Impl(const VolumeOptions& o, int classes) : slabs(classes), log(o.probability_floor) {}
  static bool key_of(const Eigen::Vector3i& block, int64_t& key) {
    for (int k = 0; k < 3; ++k)
      if (block[k] < -kBlockKeyBias || block[k] >= kBlockKeyBias) return false;
    key = (int64_t(block[0]) + kBlockKeyBias) << 42 | (int64_t(block[1]) + kBlockKeyBias) << 21 |
          (int64_t(block[2]) + kBlockKeyBias);
    return true;
  }
  static Eigen::Vector3i index_of(int64_t key) {
    return {int((key >> 42) - kBlockKeyBias), int(((key >> 21) & 0x1fffff) - kBlockKeyBias),
            int((key & 0x1fffff) - kBlockKeyBias)};
  }
  VoxelBlock& open(int64_t key) {
    auto& slot = blocks[key];
    if (!slot) {
      slot = slabs.allocate();
      slot->index = index_of(key);
    }
    return *slot;
  }
  const VoxelBlock* find(const Eigen::Vector3i& voxel, int& local) const;
  std::vector<int64_t> sorted_keys() const;
};

}  // namespace mvcnet::map
