// A scene's true surfaces as a labelled triangle mesh (mvcnet-synth writes it as each
// scene's mesh.ply): the room's walls, floor and ceiling facing into the room and every
// box's six faces facing out, four vertices per face, so every vertex carries the label
// of its face. The reference mvcnet-map's maps are scored against.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "mvcnet/data/synth/scene.h"
#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/ply.h"

namespace mvcnet::data::synth {

io::LabelledMesh scene_mesh(const Scene& scene);

// The spacing of mvcnet-synth's mesh_dense.ply: twice configs/map.yaml's map.voxel_size
// (0.02 m). Subdivided whole, the four rooms of a demo-sized world (seed 1, about 170 m^2
// of surface each, box faces included) had 1.0 to 1.5 million vertices and 57 to 83 MB
// each at the voxel size, 0.26 to 0.38 million and 15 to 21 MB at 0.04 m. The scanned
// part written (scanned_part) of the demo's 32 test rooms: 13,700 to 69,700 vertices,
// 0.7 to 3.8 MB, 67 MB in all (2026-12-18).
constexpr double kDenseMeshSpacing = 0.04;

// `mesh` with every triangle subdivided until every edge is at most `spacing`: a triangle
// (a, b, c) whose longest edge is L is cut into n^2 triangles, n = max(1, ceil(L /
// spacing)), with vertices a + (b - a) i / n + (c - a) j / n (i, j >= 0, i + j <= n), so
// every edge is an n-th of an edge of (a, b, c), at most L / n <= spacing; the winding is
// kept. Each new vertex lies on its triangle and carries the triangle's label and normal
// (those of its first vertex: scene_mesh's faces have one of each). Vertices of equal
// position, label and normal are one vertex (the two triangles of a quad share their
// diagonal's points: both compute them from the same two corners alike); where faces of
// different labels meet, each keeps its own vertex, so every vertex's label is exact.
// The ScanNet benchmark's kind of true mesh: its vertices sample the surface.
io::LabelledMesh subdivide_mesh(const io::LabelledMesh& mesh, double spacing);

// A vertex is scanned by a frame when it lies in front of the camera, projects into the
// image (the nearest pixel) and its depth is within kScannedTolerance of the frame's
// exact depth there, which is at most `max_range` (the sensor's): seen[i] is set to 1.
// mesh_dense.ply is the scanned part of the subdivided mesh (scanned_part): the ScanNet
// benchmark's true meshes are what the scan saw.
constexpr double kScannedTolerance = 0.05;  // metres (configs/map.yaml's depth_tolerance)
void mark_scanned(const io::LabelledMesh& mesh, const cv::Mat& depth_true,
                  const geometry::Pose& T_world_cam, const geometry::Pinhole& camera,
                  double max_range, std::vector<uint8_t>& seen);

// The triangles of `mesh` whose three vertices are scanned, with those vertices (in their
// order in `mesh`, each with its label and normal).
io::LabelledMesh scanned_part(const io::LabelledMesh& mesh, const std::vector<uint8_t>& scanned);

}  // namespace mvcnet::data::synth
