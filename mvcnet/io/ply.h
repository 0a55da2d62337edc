// Labelled meshes and point clouds as PLY (binary little endian), the format MeshLab,
// Open3D and CloudCompare read: per vertex x y z, optional nx ny nz, red green blue in
// the paper's palette, an int `label` (0 = none, 1..13) and a float `confidence`; per
// face the three vertex indices.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace mvcnet::io {

struct LabelledMesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;    // empty, or one per vertex
  std::vector<int32_t> labels;             // one per vertex
  std::vector<float> confidence;           // empty, or one per vertex
  std::vector<Eigen::Vector3i> triangles;  // empty for a point cloud
};

// Atomic. Colours come from the labels (nyu13_palette_rgb; above 13 grey). Sizes that
// disagree are an error naming the file.
void write_ply(const std::string& path, const LabelledMesh& mesh);

// Reads binary little endian PLY with float (or double) x y z and any of the optional
// properties above (unknown properties are skipped); faces must be triangles. Anything
// else, a truncated file or an index out of range is an error naming the file.
LabelledMesh read_ply(const std::string& path);

}  // namespace mvcnet::io
