// Sequence files: one labelled keyframe and the frames tracked to it, with their poses
// T_key_frame and a tracking-quality record. YAML, versioned; every field is
// documented in docs/design.md ("Sequence files").
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "mvcnet/geometry/pinhole.h"

namespace mvcnet::io {

struct TrackingQuality {
  std::string source = "groundtruth";  // "groundtruth" (true poses) or "odometry"
  double valid_ratio = 1.0;            // share of the keyframe's pixels with a residual
  double residual = 0.0;               // final weighted error of the alignment
  int iterations = 0;
};

struct SequenceFrame {
  double timestamp = 0;
  int offset = 0;          // frame index relative to the keyframe (negative = before)
  std::string rgb, depth;  // paths relative to the dataset folder
  Eigen::Matrix4d T_key_frame = Eigen::Matrix4d::Identity();
  TrackingQuality quality;
};

struct Sequence {
  // Version 2 added the keyframe's world pose; version 1 files are still read (without it).
  static constexpr int kVersion = 2;
  int version = kVersion;  // of the file read (written files are always kVersion)
  std::string dataset;  // folder the image paths are relative to (as written, relative to the file)
  geometry::Pinhole camera;
  double depth_scale = 5000;  // depth PNG value per metre
  double keyframe_timestamp = 0;
  std::string keyframe_rgb, keyframe_depth, keyframe_labels;
  // The keyframe's camera-to-world pose (mvcnet-track: optimised by the keyframe pose
  // graph; mvcnet-synth: the true pose). Required in version 2, absent in version 1.
  std::optional<Eigen::Matrix4d> T_world_key;
  std::vector<SequenceFrame> frames;

  // Where `dataset` points, resolved against the folder of the file it was read from.
  std::string dataset_dir;
  std::string path(const std::string& relative) const;
};

// Reads and validates: unknown keys, missing fields, wrong types, a version this build
// does not read, non-finite or non-rigid poses, and (check_files) missing image files
// are errors naming the file and the field.
Sequence read_sequence(const std::string& path, bool check_files = true);
// Atomic; always version 2, so `T_world_key` is required (an error naming the file).
void write_sequence(const std::string& path, const Sequence& sequence);

// The keyframe's world pose, or an error naming `path` (the file it was read from) when
// the file is version 1 and has none.
const Eigen::Matrix4d& keyframe_world_pose(const Sequence& sequence, const std::string& path);

// A timestamp as the TUM lists and file names write it ("%.6f" seconds).
std::string format_timestamp(double seconds);

// The keyframe's name, "<scene>_<keyframe timestamp>" (format_timestamp), where <scene>
// is the folder holding the sequences/ folder of `path` (the layout mvcnet-track and
// mvcnet-synth write), else `path`'s own folder. From the keyframe, not the file's name:
// a copied or linked sequence file names the same keyframe, and is refused as a repeat
// where keyframes are collected. Predictions and their evaluation are named by it.
std::string keyframe_name(const std::string& path, const Sequence& s);
// The same, reading the sequence file at `path`.
std::string sequence_name(const std::string& path);

// Reads every image of the sequence and checks it has the camera's size (and the depth
// is 16-bit, the labels 8-bit): errors name the file and the field.
void check_sequence_images(const Sequence& sequence);

}  // namespace mvcnet::io
