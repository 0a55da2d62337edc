// mvcnet-map's settings: the `map`, `render` and `evaluate` sections of a config
// (configs/map.yaml documents every key with its default).
#pragma once

#include <string>

#include "mvcnet/config/config.h"

namespace mvcnet::map {

struct VolumeOptions {
  // 2 cm voxels and a 4-voxel truncation: the room scale of KinectFusion-style maps
  // (Open3D's own reconstruction system uses 4 cm / 3 voxels for larger scenes).
  double voxel_size = 0.02;  // metres
  // Of the TSDF, metres. A voxel also receives a view's class probabilities when its depth
  // is within this of the depth measured at the pixel it projects onto (a difference
  // along the optical axis; Open3D's TSDF measures along the ray, so at the image's
  // corners the label band reaches up to about 1.2 times as far).
  double truncation = 0.08;
  double depth_min = 0.1, depth_max = 4.0;  // metres; depth outside is not integrated
  // Class probabilities are clamped below to this before their logarithms are summed, so
  // one view's near-zero probability cannot veto a class every other view supports.
  double probability_floor = 1e-4;
};

struct RenderOptions {
  int width = 640, height = 480;  // of each of the two views (top, perspective)
  // The top view leaves out what lies above this share of the map's height range (the
  // ceiling), so the room is seen from above.
  double cut = 0.8;
};

struct EvaluateOptions {
  // A map vertex is seen by a labelled view when its depth there is within this of the
  // view's depth measurement.
  double depth_tolerance = 0.05;  // metres
  // Completeness: the share of the true surface seen by the views with a map vertex
  // within this distance (3D reconstruction benchmarks use 2-5 cm at room scale).
  double distance_threshold = 0.05;  // metres
  double sample_spacing = 0.02;      // of the points sampled on the true surface, metres
  // Also the completeness of the surface any frame of the sequence files sees (at its
  // true pose), not only the keyframes: reads every frame's depth (map.geometry
  // all_frames reads it anyway).
  bool scanned = false;
};

struct MapOptions {
  VolumeOptions volume;
  RenderOptions render;
  EvaluateOptions evaluate;
  std::string source = "fused";  // "fused" or "single": which of mvcnet-fuse's probabilities
  // "keyframes": the keyframes' depth and labels; "all_frames": also the depth of every
  // other frame of the sequence files (their poses: T_world_key T_key_frame), into the
  // TSDF only, while labels still come from the keyframes alone (SemanticFusion's split
  // of geometry and semantics).
  std::string geometry = "keyframes";
  // A map whose estimated memory (memory_estimate.h) exceeds this is refused before it is
  // built; 0: the memory available to the process (MemAvailable, cgroup, ulimit -v).
  double max_memory_gb = 0;
  // --label-mesh: a vertex with no observed neighbour voxel takes the nearest observed
  // voxel within this, metres (the completeness threshold of evaluate, by default).
  double label_mesh_distance = 0.05;
};

// Reads the three sections of `root`; errors name the file and key.
MapOptions read_map_options(config::Section root);

}  // namespace mvcnet::map
