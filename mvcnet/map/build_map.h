// mvcnet-map's job: every keyframe of one scene's sequence files, with mvcnet-fuse's
// class probabilities, its depth and its world pose (sequence files version 2),
// integrated into a SemanticVolume (map.geometry all_frames: the depth of every other
// frame of the sequence files too, without labels); written under OUT/, atomically:
//   map.ply      the labelled mesh (palette colours, int label, float confidence)
//   points.ply   the labelled point cloud (the TSDF's zero crossing)
//   map.png      top and perspective views with a legend
//   summary.json voxels, memory, time, class band volumes and areas, (--evaluate) the scores
//   scores.md    one Markdown table row of the scores (the demo's map table)
//   volume.mvcmap (--save-map) the map itself, to continue with --resume
//   benchmark.md (--evaluate, a true mesh_dense.ply) the ScanNet benchmark's IoUs of the
//                map and of the keyframe vote, and vertex_labels{,_gt,_vote}/<scene>.txt
// Several scenes (no --scene): each scene's map in OUT/<scene>/, and OUT/summary.json,
// scores.md and benchmark.md across them (one confusion matrix summed over the scenes),
// with every scene's vertex label files in OUT/vertex_labels{,_gt,_vote}/.
#pragma once

#include <string>
#include <vector>

#include "mvcnet/eval/vertex_labels.h"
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
  // The map file (volume_file.h): --save-map writes OUT/volume.mvcmap; --resume FILE
  // continues that map, integrating only the keyframes it does not hold (one scene;
  // map.geometry keyframes; the file's settings must equal the config's).
  bool save_volume = false;
  std::string resume;
  MapOptions map;
  std::string config_yaml;  // the resolved configuration, recorded in summary.json
  bool progress = true;
};

// The ScanNet 3D benchmark's scores of the true mesh's vertices (the synthetic world's
// mesh_dense.ply): labelled by the map (SemanticVolume::label_any_mesh, the --label-mesh
// rule) and by the keyframe vote (keyframe_vote_labels), each added to a confusion matrix
// by eval::add_vertex_labels.
struct VertexBenchmark {
  bool evaluated = false;
  std::vector<int64_t> map_counts, vote_counts;  // eval::ConfusionMatrix::counts()
  int64_t classes = 0;
  int64_t scenes = 0, vertices = 0, ignored = 0;  // true vertices; of those outside the set
  int64_t map_labelled = 0, vote_labelled = 0;    // evaluated true vertices given a label
  // From the counts (eval::VertexScores: scores.ious nullopt where a class has none).
  eval::VertexScores map() const;
  eval::VertexScores vote() const;
  void add(const VertexBenchmark& other);  // another scene's
};

struct BuildMapSummary {
  std::string scene;
  std::string poses;  // "true" (every frame's quality.source is groundtruth) or "tracked"
  std::string geometry = "keyframes";  // map.geometry
  int keyframes = 0;
  int depth_frames = 0;  // frames integrated for their depth only (map.geometry all_frames)
  int resumed_keyframes = 0;  // keyframes the --resume map already held
  int64_t vertices = 0, triangles = 0;
  double ms_per_keyframe = 0;  // integration time per keyframe (with the depth-only frames')
  int64_t bytes = 0;
  bool evaluated_views = false, evaluated_surface = false;
  double view_accuracy = 0, view_miou = 0;  // 3D labels against the views
  double mean_distance = 0, median_distance = 0, completeness = 0;
  double surface_accuracy = 0, surface_miou = 0;  // against the true surface
  bool evaluated_scanned = false;                 // evaluate.scanned
  double completeness_scanned = 0;
  std::vector<int64_t> view_counts, surface_counts;  // the confusion matrices' counts
  VertexBenchmark benchmark;
  std::vector<std::string> class_names;
};

// One scene's map into options.out: the one scene of the sequences, or options.scene
// (several scenes without it are an error naming them).
BuildMapSummary build_map(const BuildMapOptions& options);

struct BuildMapsSummary {
  bool several = false;  // each scene in OUT/<scene>/
  std::vector<BuildMapSummary> scenes;
  // Across the scenes: sums (keyframes, vertices, bytes), scores from the summed confusion
  // matrices, distances and completeness the mean of the scenes'. Scene "all".
  BuildMapSummary total;
};

// What mvcnet-map runs: build_map for one scene (options.scene, or the only one), else
// every scene of the sequences (--split) in OUT/<scene>/ and the summary across them.
BuildMapsSummary build_maps(const BuildMapOptions& options);

// The header of scores.md's table, and its row for one map.
std::string scores_table_header();
std::string scores_table_row(const BuildMapSummary& summary, const std::string& source);
// benchmark.md: the ScanNet benchmark's table (mean and per-class IoU, %) with a row for
// the map and one for the keyframe vote; `names` the classes.
std::string benchmark_table_header(const std::vector<std::string>& names);
std::string benchmark_table_rows(const BuildMapSummary& summary, const std::string& source,
                                 const std::vector<std::string>& names);

}  // namespace mvcnet::map
