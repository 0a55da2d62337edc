// mvcnet-train's job: a variant trained from a TrainConfig into its run folder:
//   config.resolved.yaml, metrics.jsonl (one JSON object per log interval and per
//   validation), curves.png, checkpoints/last.pt and checkpoints/best.pt (by validation
//   mIoU), summary.json, and model.pt (TorchScript, from the best checkpoint, or the
//   last one when nothing was validated).
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "mvcnet/train/train_config.h"

namespace mvcnet::train {

struct TrainOptions {
  std::string config_yaml;  // the resolved config, recorded in the run folder and checkpoints
  bool resume = false;      // continue from OUTPUT/checkpoints/last.pt
  // Stop after this many iterations in this process, with a checkpoint (0: run to the
  // end). For time-limited jobs: a later --resume continues exactly.
  int64_t stop_after = 0;
  bool progress = true;
};

struct TrainResult {
  int64_t iteration = 0;  // iterations done
  bool finished = false;  // reached config.iterations (model.pt written)
  double best_miou = -1;
  int64_t best_iteration = 0;
  double seconds = 0;  // this process
};

// A non-finite loss: training stops, the last checkpoint written before stays.
struct TrainingDiverged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

TrainResult train(const TrainConfig& config, const TrainOptions& options);

// Throws TrainingDiverged naming the iteration and the first scale (0 = 1/16 ... 4 = 1/1)
// whose loss is NaN or infinite.
void check_finite_losses(int64_t iteration, const std::vector<double>& scale_losses,
                         const std::string& last_checkpoint);

}  // namespace mvcnet::train
