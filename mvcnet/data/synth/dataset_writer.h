// mvcnet-synth's job: scenes in the TUM RGB-D layout, with labels, the true poses and
// sequence files built from them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mvcnet/data/synth/renderer.h"

namespace mvcnet::data::synth {

struct DatasetOptions {
  std::string out;
  int scenes = 4;
  int frames = 300;  // per scene
  int width = 320, height = 240;
  uint64_t seed = 0;
  double fps = 30;
  int keyframe_every = 30;  // sequence files: a keyframe every K frames
  int radius = 15;          // ... with the frames up to this far on either side
  double test_fraction =
      0.25;  // share of scenes in the test split (>= 1 scene when > 0 and scenes > 1)
  // Share of scenes in a validation split ("val" in splits.yaml), taken from the training
  // scenes: for choosing a model (train.early_stop_patience) without the test rooms.
  double val_fraction = 0;
  // NYUv2's situation: label images for the keyframes only (the other frames are
  // unlabelled), keyframes.txt naming them, and sequence files whose views are never
  // another labelled keyframe.
  bool sparse_labels = false;
  // Which scenes get mesh_dense.ply (the scanned part of the true mesh, vertices every
  // kDenseMeshSpacing: what the ScanNet benchmark's rules score): "test" (the scenes of
  // the test split, which maps are scored on), "all" or "none".
  std::string dense_mesh = "test";
  SensorOptions sensor;
  bool progress = true;
};

struct DatasetSummary {
  int frames = 0, sequences = 0;
  double seconds = 0;
  std::vector<std::string> train, val, test;  // scene folder names
};

// Writes DIR/scene_NNN/{rgb,depth,label}/<timestamp>.png (label/: every frame, or the
// keyframes only with sparse_labels, then also keyframes.txt), rgb.txt, depth.txt,
// associations.txt, groundtruth.txt (timestamp tx ty tz qx qy qz qw, camera to
// world), camera.yaml, mesh.ply (the true surfaces, labelled: scene_mesh), mesh_dense.ply
// (the scanned part, subdivided: vertices every kDenseMeshSpacing; the scenes dense_mesh
// names),
// sequences/<keyframe
// timestamp>.yaml, and DIR/splits.yaml. The same options give the same bytes.
DatasetSummary write_dataset(const DatasetOptions& options);

// The camera of a synthetic image of width x height (a Kinect-like 62 deg field of view).
geometry::Pinhole synthetic_camera(int width, int height);

// One picture of a scene: rows of RGB | depth | labels for `rows` frames spread over it.
void write_preview(const DatasetOptions& options, int scene, int rows, const std::string& path);

}  // namespace mvcnet::data::synth
