// TUM RGB-D folders (and mvcnet-synth's, which use the same layout): rgb.txt,
// depth.txt and groundtruth.txt, colour and depth associated one to one by timestamp.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "mvcnet/geometry/pinhole.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/sequence_file.h"

namespace mvcnet::data {

struct TumFrame {
  double rgb_time = 0, depth_time = 0;
  std::string rgb, depth;                     // paths relative to the dataset folder
  std::optional<geometry::Pose> T_world_cam;  // ground truth interpolated at rgb_time, when known
};

struct TumDataset {
  std::string dir;
  geometry::Pinhole camera;
  double depth_scale = 5000;
  // "camera.yaml", the camera file given (--camera), or assumed: "fr1", "fr2", "fr3"
  // (the TUM benchmark's published values) or "default" (525 px, 640x480).
  std::string intrinsics_source;
  std::vector<TumFrame> frames;  // in time order
};

using io::format_timestamp;  // "%.6f" seconds, as the TUM lists and file names write it

// "timestamp filename" lines ('#' comments); errors name the file and the line.
// only_complete_lines: a last line without its newline is left out (a list a recorder is
// still writing: mvcnet-live --follow).
std::vector<std::pair<double, std::string>> read_tum_list(const std::string& path,
                                                          bool only_complete_lines = false);
// "timestamp tx ty tz qx qy qz qw" lines (camera to world).
std::vector<std::pair<double, geometry::Pose>> read_tum_trajectory(const std::string& path);
// Writes the same format, atomically.
void write_tum_trajectory(const std::string& path,
                          const std::vector<std::pair<double, geometry::Pose>>& poses);

// Intrinsics for a TUM sequence from its folder name (freiburg1/fr1, 2, 3; the
// benchmark's published values), else the default 525 / 319.5 / 239.5 (640x480).
geometry::Pinhole tum_intrinsics(const std::string& sequence_name, std::string* source = nullptr);

// The TUM tools' associate.py matching: (rgb, depth) index pairs within max_dt seconds,
// taken in order of increasing time difference with each frame used at most once, sorted
// by rgb time. (Pairing each rgb frame with its nearest depth frame independently uses a
// depth image twice where the sensor dropped one, pairing colour with depth from another
// instant: 7 of the 60 frames of the tum_fr1_rpy_400 sample.)
std::vector<std::pair<size_t, size_t>> associate(
    const std::vector<std::pair<double, std::string>>& rgb,
    const std::vector<std::pair<double, std::string>>& depth, double max_dt);

// Whether the intrinsics and depth scale were assumed (no camera file): a recording
// from another sensor would be read with TUM's 5000 units per metre and 525 px.
bool camera_assumed(const TumDataset& dataset);

// The folder's camera alone (read_tum_dataset's rule below; no frames read).
TumDataset read_tum_camera(const std::string& dir, const std::string& camera_file = "");
// Reads a folder: `camera_file` when given (a camera.yaml elsewhere, mvcnet-track's
// --camera), else camera.yaml beside the lists, else the name rule; pairs rgb and
// depth frames with associate() (unpaired frames are dropped); adds
// ground truth (interpolated between the poses around the colour timestamp, each
// within max_dt; else the nearest within max_dt) where groundtruth.txt exists.
TumDataset read_tum_dataset(const std::string& dir, double max_dt = 0.02,
                            const std::string& camera_file = "");

}  // namespace mvcnet::data
