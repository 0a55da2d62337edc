// How a volume's voxels label points (SemanticVolume and ReferenceVolume share it; their
// voxels store the log-probabilities differently). `Voxels` gives
//   bool observed(const Eigen::Vector3i& voxel) const;
//   void add(const Eigen::Vector3i& voxel, double w, std::vector<double>& L) const;
//     (L[k] += w * log p_k of an observed voxel)
// Voxel centres sit at (i + 0.5) * voxel_size.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

#include "mvcnet/io/ply.h"

namespace mvcnet::map {

// The observed voxels among the eight around `position`, summed with trilinear weights
// into L (K entries); returns the weights' sum (0: none).
template <typename Voxels>
double neighbour_log_sum(const Voxels& voxels, double voxel_size, const Eigen::Vector3f& position,
                         std::vector<double>& L) {
  const Eigen::Vector3d f = position.cast<double>() / voxel_size - Eigen::Vector3d::Constant(0.5);
  const Eigen::Vector3d base = f.array().floor();
  const Eigen::Vector3d t = f - base;
  std::fill(L.begin(), L.end(), 0.0);
  double weight = 0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3i corner(int(base.x()) + (c & 1), int(base.y()) + ((c >> 1) & 1),
                                 int(base.z()) + ((c >> 2) & 1));
    const double w = ((c & 1) ? t.x() : 1 - t.x()) * (((c >> 1) & 1) ? t.y() : 1 - t.y()) *
                     (((c >> 2) & 1) ? t.z() : 1 - t.z());
    if (w <= 0 || !voxels.observed(corner)) continue;
    voxels.add(corner, w, L);
    weight += w;
  }
  return weight;
}

// Each vertex: label = argmax + 1 of its neighbours' weighted sum, confidence = that
// class's posterior; 0 and 0 where no neighbour was observed.
template <typename Voxels>
void label_vertices(const Voxels& voxels, double voxel_size, int K, io::LabelledMesh& mesh) {
  const size_t n = mesh.positions.size();
  mesh.labels.assign(n, 0);
  mesh.confidence.assign(n, 0.f);
#pragma omp parallel
  {
    std::vector<double> L(static_cast<size_t>(K), 0.0);  // one per thread, not per vertex
#pragma omp for schedule(static)
    for (size_t i = 0; i < n; ++i) {
      const double weight = neighbour_log_sum(voxels, voxel_size, mesh.positions[i], L);
      if (weight <= 0) continue;
      const int best = int(std::max_element(L.begin(), L.end()) - L.begin());
      double z = 0;
      for (const double l : L) z += std::exp((l - L[size_t(best)]) / weight);
      mesh.labels[i] = best + 1;
      mesh.confidence[i] = float(1.0 / z);
    }
  }
}

// --label-mesh's rule: label_vertices', else the nearest observed voxel whose centre lies
// within `max_distance`, else 0. Returns the posteriors, [V][K] (0 where unlabelled).
template <typename Voxels>
std::vector<float> label_any_mesh(const Voxels& voxels, double voxel_size, int K,
                                  io::LabelledMesh& mesh, double max_distance) {
  const size_t n = mesh.positions.size();
  mesh.labels.assign(n, 0);
  mesh.confidence.assign(n, 0.f);
  std::vector<float> posterior(n * size_t(K), 0.f);
  const double vs = voxel_size;
  const int reach = int(std::ceil(max_distance / vs));
#pragma omp parallel
  {
    std::vector<double> L(static_cast<size_t>(K), 0.0);
#pragma omp for schedule(dynamic, 256)
    for (size_t i = 0; i < n; ++i) {
      // The map's own rule, with log-probabilities scaled by 1 / weight.
      double weight = neighbour_log_sum(voxels, vs, mesh.positions[i], L);
      if (weight <= 0) {
        weight = 1;
        const Eigen::Vector3d p = mesh.positions[i].cast<double>();
        const Eigen::Vector3d f = p / vs - Eigen::Vector3d::Constant(0.5);
        const Eigen::Vector3i centre = f.array().round().cast<int>();
        double best = max_distance * max_distance;
        bool found = false;
        Eigen::Vector3i nearest;
        for (int dz = -reach; dz <= reach; ++dz)
          for (int dy = -reach; dy <= reach; ++dy)
            for (int dx = -reach; dx <= reach; ++dx) {
              const Eigen::Vector3i v = centre + Eigen::Vector3i(dx, dy, dz);
              const double d2 =
                  ((v.cast<double>() + Eigen::Vector3d::Constant(0.5)) * vs - p).squaredNorm();
              if (d2 > best || !voxels.observed(v)) continue;
              best = d2;
              nearest = v;
              found = true;
            }
        if (!found) continue;
        voxels.add(nearest, 1.0, L);  // L was zeroed by neighbour_log_sum
      }
      const int best = int(std::max_element(L.begin(), L.end()) - L.begin());
      double z = 0;
      for (const double l : L) z += std::exp((l - L[size_t(best)]) / weight);
      for (int k = 0; k < K; ++k)
        posterior[i * size_t(K) + size_t(k)] =
            float(std::exp((L[size_t(k)] - L[size_t(best)]) / weight) / z);
      mesh.labels[i] = best + 1;
      mesh.confidence[i] = float(1.0 / z);
    }
  }
  return posterior;
}

}  // namespace mvcnet::map
