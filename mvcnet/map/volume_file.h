// The map file SemanticVolume::save writes and SemanticVolume::load reads (mvcnet-map's
// OUT/volume.mvcmap, reloaded with --resume). Little-endian, in this order:
//   char[8]   "MVCNETMP"
//   uint32    format version (kVolumeFileVersion)
//   uint32    block side (8) and uint32 classes K
//   float64   voxel_size, truncation, depth_min, depth_max, probability_floor
//   uint32    K, then K class names (uint32 length + UTF-8 bytes)
//   uint32    V, then V names of the views integrated so far (the same encoding)
//   uint64    B blocks, then B blocks in ascending key order, each:
//               int32[3] block coordinates, float32[512] tsdf, float32[512] weight,
//               uint16[512] label count, int16[512][K] quantised log-posteriors
//   uint64    FNV-1a 64 of every byte before it
// Reading checks the magic, the version, the settings' ranges, that the size equals what
// the header implies, and the checksum: a truncated, extended or corrupted file is an
// error naming it, before anything is built.
#pragma once

#include <cstdint>

namespace mvcnet::map {

inline constexpr uint32_t kVolumeFileVersion = 1;

}  // namespace mvcnet::map
