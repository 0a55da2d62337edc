// The semantic map: one sparse grid of 8^3-voxel blocks, allocated along each view's
// truncation band, whose voxels hold the TSDF (Open3D's legacy rule: the distance along
// the ray, truncated, averaged with weight 1 per view) and accumulated class
// log-probabilities: each view adds log p(c | view) to every voxel within the truncation
// of its measured surface, once per view, so a voxel's posterior is the normalised
// product of its views' probabilities (the Bayesian rule SemanticFusion applies per
// surfel, with a uniform prior). The log-probabilities are 16-bit (quantised_log.h: the
// error bound), kept relative to the voxel's best class; TSDF and labels are written in
// one pass. Marching cubes and point extraction are Open3D's, run on a copy of the TSDF.
// ReferenceVolume (reference_volume.h) is the first implementation the tests compare with.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <vector>

#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/io/ply.h"
#include "mvcnet/map/map_options.h"

namespace mvcnet::map {

struct MapView {
  cv::Mat depth;  // CV_32F metres (0 = missing), camera.width x camera.height
  geometry::Pinhole camera;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  // Class probabilities [K][rows][cols], C order: any resolution (mvcnet-fuse writes the
  // model's); a depth pixel takes the probabilities of the pixel covering it.
  const float* probabilities = nullptr;
  int64_t rows = 0, cols = 0;
};

struct VolumeStatistics {
  int64_t tsdf_units = 0, tsdf_voxels = 0;     // blocks holding the TSDF and their voxels
  int64_t label_blocks = 0, label_voxels = 0;  // blocks holding labels; voxels observed
  int64_t tsdf_bytes = 0, label_bytes = 0;     // memory held by each part
  double allocated_m3 = 0;                     // volume of the blocks
};

// The accumulated evidence at one voxel.
struct VoxelPosterior {
  // K log-posteriors, log p(c | views) (empty: never observed). ReferenceVolume's are the
  // unnormalised sums of the views' log-probabilities.
  std::vector<double> log_probability;
  int observations = 0;
};

// `depth` (CV_32F metres) with what lies outside [depth_min, depth_max] (or is not
// finite) set to 0, missing: the depth a SemanticVolume integrates.
cv::Mat depth_in_range(const cv::Mat& depth, const VolumeOptions& options);

class SemanticVolume {
 public:
  static constexpr int kBlock = 8;  // blocks of 8^3 voxels
  SemanticVolume(const VolumeOptions& options, int classes);
  // A map saved by save(): its settings, classes and blocks, checked (volume_file.h).
  static std::unique_ptr<SemanticVolume> load(const std::string& path,
                                              std::vector<std::string>* class_names = nullptr,
                                              std::vector<std::string>* views = nullptr);
  // The whole map in one file, atomically (volume_file.h documents the format): its
  // settings, `class_names` (K of them) and the names of the `views` integrated so far.
  void save(const std::string& path, const std::vector<std::string>& class_names,
            const std::vector<std::string>& views) const;
  ~SemanticVolume();
  SemanticVolume(const SemanticVolume&) = delete;
  SemanticVolume& operator=(const SemanticVolume&) = delete;

  // Errors (wrong sizes, no probabilities) name `where`.
  void integrate(const MapView& view, const std::string& where);
  // The depth alone into the TSDF (view.probabilities unused): geometry from frames whose
  // labels are not integrated (SemanticFusion's split of geometry and semantics).
  void integrate_depth(const MapView& view, const std::string& where);
  // The labels alone (the TSDF untouched): integrate_depth(v) and later
  // integrate_labels(v), with other views' passes between them, leave the map that
  // integrate(v) in the depth pass's place leaves, bit for bit (neither part reads the
  // other's, and the label pass opens no block the depth pass did not).
  // mvcnet-live puts a keyframe's depth in the map when it is tracked and its labels once
  // the views around it are fused.
  void integrate_labels(const MapView& view, const std::string& where);
  // The zero crossing as triangles, with vertex normals; each vertex labelled by the
  // trilinearly weighted sum of its eight neighbouring voxels' log-probabilities (those
  // observed): label = argmax + 1, confidence = that class's posterior; 0 and 0 where no
  // neighbour was observed.
  // Extracted a chunk of `chunk_blocks`^3 blocks at a time (Open3D's marching cubes need
  // a copy of the TSDF at 48 bytes a voxel: one chunk's at a time); any chunk size gives
  // the same triangles.
  static constexpr int kExtractChunk = 8;
  io::LabelledMesh extract_mesh(int chunk_blocks = kExtractChunk) const;
  // The zero crossing as points (Open3D's ExtractPointCloud), labelled the same way.
  io::LabelledMesh extract_points(int chunk_blocks = kExtractChunk) const;
  // Labels any mesh's vertices (mvcnet-map --label-mesh): a vertex with an observed
  // neighbour voxel as extract_mesh labels its own; else the nearest observed voxel whose
  // centre lies within `max_distance` metres; else label 0. Returns each vertex's
  // posterior, [V][K] row-major (all 0 for an unlabelled vertex); fills mesh.labels and
  // mesh.confidence.
  std::vector<float> label_any_mesh(io::LabelledMesh& mesh, double max_distance) const;
  VoxelPosterior posterior(const Eigen::Vector3i& voxel) const;
  // The voxel whose cell [i, i + 1) * voxel_size holds `point` (voxel centres at
  // (i + 0.5) * voxel_size, Open3D's lattice).
  Eigen::Vector3i voxel_of(const Eigen::Vector3d& point) const;
  // Observed voxels by argmax class (index 0..K-1).
  std::vector<int64_t> class_voxels() const;
  VolumeStatistics statistics() const;
  // The statistics integrating `views` (probabilities unused) would end with, counted
  // without allocating anything: the blocks each view touches, by integrate's own
  // sampling. Counting stops once the bytes pass `stop_above` (the result is then a lower
  // bound above it).
  static VolumeStatistics predict_statistics(const std::vector<MapView>& views,
                                             const VolumeOptions& options, int classes,
                                             int64_t stop_above = INT64_MAX);
  int classes() const { return K_; }
  const VolumeOptions& options() const { return options_; }
  struct Impl;  // semantic_volume_impl.h: the blocks, shared with volume_file.cpp

 private:
  void integrate_view(const MapView& view, const std::string& where, bool tsdf, bool labels);
  void label_vertices(io::LabelledMesh& mesh) const;
  std::unique_ptr<Impl> impl_;
  VolumeOptions options_;
  int K_;
};

}  // namespace mvcnet::map
