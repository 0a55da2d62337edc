// The map as it was first built, kept as the reference the tests and the benchmark hold
// SemanticVolume to: geometry in Open3D's ScalableTSDFVolume (its integration, units of
// 16^3 voxels), labels as float32 sums of log-probabilities in blocks of their own, two
// passes per view. Same rules and same public interface as SemanticVolume (its header
// documents them), less saving and the memory forecast.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <vector>

#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/io/ply.h"
#include "mvcnet/map/map_options.h"
#include "mvcnet/map/semantic_volume.h"

namespace mvcnet::map {

class ReferenceVolume {
 public:
  static constexpr int kBlock = SemanticVolume::kBlock;
  ReferenceVolume(const VolumeOptions& options, int classes);
  ~ReferenceVolume();
  ReferenceVolume(const ReferenceVolume&) = delete;
  ReferenceVolume& operator=(const ReferenceVolume&) = delete;

  // Errors (wrong sizes, no probabilities) name `where`.
  void integrate(const MapView& view, const std::string& where);
  // The depth alone into the TSDF (view.probabilities unused): geometry from frames whose
  // labels are not integrated (SemanticFusion's split of geometry and semantics).
  void integrate_depth(const MapView& view, const std::string& where);
  // The zero crossing as triangles, with vertex normals; each vertex labelled by the
  // trilinearly weighted sum of its eight neighbouring voxels' log-probabilities (those
  // observed): label = argmax + 1, confidence = that class's posterior; 0 and 0 where no
  // neighbour was observed.
  io::LabelledMesh extract_mesh() const;
  // The zero crossing as points (Open3D's ExtractPointCloud), labelled the same way.
  io::LabelledMesh extract_points() const;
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
  int classes() const { return K_; }
  const VolumeOptions& options() const { return options_; }
  struct Impl;  // in reference_volume.cpp

 private:
  void label_vertices(io::LabelledMesh& mesh) const;
  std::unique_ptr<Impl> impl_;
  VolumeOptions options_;
  int K_;
};

}  // namespace mvcnet::map
