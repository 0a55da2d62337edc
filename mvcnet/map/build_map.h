// mvcnet-map's job: every keyframe of one scene's sequence files, with mvcnet-fuse's
// class probabilities, its depth and its world pose (sequence files version 2),
// integrated into a SemanticVolume; written under OUT/, atomically:
//   map.ply      the labelled mesh (palette colours, int label, float confidence)
//   points.ply   the labelled point cloud (the TSDF's zero crossing)
//   map.png      top and perspective views with a legend
//   summary.json voxels, memory, time, class band volumes and areas, (--evaluate) the scores
//   scores.md    one Markdown table row of the scores (the demo's map table)
#pragma once

#include <string>
#include <vector>

#include "mvcnet/map/map_options.h"

namespace mvcnet::map {

struct BuildMapOptions {
  std::string fused;                   // mvcnet-fuse's output folder (probabilities/)
  std::vector<std::string> sequences;  // folders of */sequences/*.yaml, or sequence files
  std::string split;                   // only the scenes of this split of splits.yaml
  std::string scene;                   // the scene to map when the sequences hold several
  std::string out;
  // Any mesh to label from the map (the ScanNet benchmark's submission): OUT/vertex_labels/
  // <scene>.txt (one class id per vertex, in its order) and OUT/vertex_probabilities/
  // <scene>.npy ([V][K] float32).
  std::string label_mesh;
  bool evaluate = false;
  MapOptions map;
  std::string config_yaml;  // the resolved configuration, recorded in summary.json
  bool progress = true;
};

struct BuildMapSummary {
  std::string scene;
  std::string poses;  // "true" (every frame's quality.source is groundtruth) or "tracked"
  int keyframes = 0;
  int64_t vertices = 0, triangles = 0;
  double ms_per_keyframe = 0;
  int64_t bytes = 0;
  bool evaluated_views = false, evaluated_surface = false;
  double view_accuracy = 0, view_miou = 0;  // 3D labels against the views
  double mean_distance = 0, median_distance = 0, completeness = 0;
  double surface_accuracy = 0, surface_miou = 0;  // against the true surface
};

BuildMapSummary build_map(const BuildMapOptions& options);

// The header of scores.md's table, and its row for one map.
std::string scores_table_header();
std::string scores_table_row(const BuildMapSummary& summary, const std::string& source);

}  // namespace mvcnet::map
