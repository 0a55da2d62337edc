// mvcnet-fuse's job (paper Sec. V-C), in stages load -> choose views -> predict -> fuse
// -> write: for every keyframe, N frames sampled uniformly over its sequence are
// predicted, their class scores warped into the keyframe with the sequence's poses and
// depths and summed with the keyframe's own (Bayesian fusion, model/bayesian_fusion.h:
// the softmax of the sum is the normalised product of the views' probabilities; pixels
// no frame sees keep the keyframe's prediction).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mvcnet/dist/world.h"
#include "mvcnet/model/predictor.h"

namespace mvcnet::fusion {

struct FuseOptions {
  std::vector<std::string> sequences;  // folders of */sequences/*.yaml, or sequence files
  std::string scene;                   // only this scene's keyframes (its dataset folder's name)
  std::string split;                   // with splits.yaml in those folders: that split's scenes
  // Written whole: an earlier mvcnet-fuse output there is replaced, any other content
  // refused (io::claim_output_folder); the folder is locked while fusing.
  std::string out;
  std::string model;           // the model file, when there is one: never written over
  int views = 50;              // frames fused into each keyframe (all when a sequence has fewer)
  int batch = 8;               // views per network call
  bool probabilities = false;  // also write the fused class probabilities (.npy)
  bool progress = true;
  // Several processes (null: one): rank r fuses the keyframes i with i % size == r and
  // rank 0 writes the merged summary.json; the keyframe outputs are the files one
  // process writes.
  std::shared_ptr<dist::World> world;
};

struct FuseSummary {
  int processes = 1;
  int keyframes = 0;
  double views_per_keyframe = 0;
  double seconds = 0;                                           // wall time of the run
  double load_s = 0, network_s = 0, fusion_s = 0, write_s = 0;  // summed over the processes
  double keyframes_per_s() const { return seconds > 0 ? keyframes / seconds : 0; }
  // Warping + fusion over warping + fusion + network.
  double fusion_share() const {
    return network_s + fusion_s > 0 ? fusion_s / (network_s + fusion_s) : 0;
  }
};

// Frame indices (into frames sorted by offset, 0..count-1) sampled uniformly: all when
// count <= views, else `views` indices spread evenly from the first to the last.
std::vector<int> uniform_views(int count, int views);

// Writes OUT/single/<name>.png and OUT/fused/<name>.png (labels 1..K), OUT/color/
// <name>_{single,fused}.png (the paper's colours), OUT/gt/<name>.png (the keyframe's
// labels at the model resolution, where it has them), OUT/probabilities/<name>.npy with
// `probabilities`, OUT/views/<name>/<frame>.png (every fused view's own labels, for
// mvcnet-eval's consistency) and OUT/summary.json (with each keyframe's sequence file);
// <name> = io::keyframe_name. All atomic.
FuseSummary fuse_sequences(model::Predictor& predictor, const FuseOptions& options);

}  // namespace mvcnet::fusion
