// mvcnet-prepare-nyu's job: the official NYU Depth v2 downloads (the labeled .mat and
// the raw scene folders) -> the project's frames and keyframe lists, in the TUM-like
// layout that mvcnet-track and the training data pipeline read.
#pragma once

#include <string>

#include "mvcnet/data/nyu/class_maps.h"

namespace mvcnet::data::nyu {

struct PrepareOptions {
  std::string labeled;  // nyu_depth_v2_labeled.mat
  std::string raw;      // folder holding the raw scene folders (bedroom_0001/, ...)
  std::string out;
  ClassSet classes = ClassSet::k13;
  int radius =
      15;  // raw frames kept on either side of each labeled frame (as every tool's --radius)
  int limit = -1;  // only the first N labeled frames (-1: all 1449)
  bool progress = true;
};

struct PrepareSummary {
  int keyframes = 0, raw_frames = 0, missing_raw_scenes = 0;
  int train_scenes = 0, val_scenes = 0, test_scenes = 0;  // splits.yaml
};

// Writes OUT/<scene>/{rgb,depth,label}/<timestamp>.png (depth in the colour camera,
// metres = value / 5000; labels only for labelled frames), rgb.txt, depth.txt,
// associations.txt, camera.yaml (the colour camera), keyframes.txt ("timestamp
// labeled_index split" per labelled frame), and OUT/splits.yaml (train; val: every 10th
// official training scene by name, held out for model selection; test: the official one). A
// labelled frame whose raw scene is missing keeps its keyframe without neighbours (counted). The
// keyframe images are the labeled set's own (colour, depth with holes when the file
// has rawDepths, labels mapped to the chosen classes).
PrepareSummary prepare_nyu(const PrepareOptions& options);

}  // namespace mvcnet::data::nyu
