// A training checkpoint: the model (model_checkpoint's keys, so mvcnet-export and
// mvcnet-fuse read it as a model), the optimiser, and the trainer's state: iteration,
// data-sampler position, RNG state, best validation score, metric history and the
// resolved config. Written atomically.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/model_info.h"
#include "mvcnet/train/early_stopping.h"

namespace mvcnet::train {

// What a run has done so far, besides the weights and the optimiser: checkpointed.
struct TrainingProgress {
  int64_t iteration = 0;         // iterations done
  int64_t epoch = 0, batch = 0;  // the sampler position of the next batch
  // The best validation so far (-1: none yet) and the stopping rule's count.
  StoppingState stopping;
  std::string stop_reason;           // "" while running; plateau once the rule stopped the run
  double elapsed_s = 0;              // training time so far, over all resumptions
  std::vector<std::string> history;  // metrics.jsonl lines so far
  std::vector<double> train_curve;   // (iteration, loss, pixel accuracy) triples
  std::vector<double> val_curve;     // (iteration, pixel acc, class acc, mIoU) quadruples
  std::string config;                // the resolved config (YAML)
  torch::Tensor rng;                 // the default CPU generator's state (rank 0's)
  // A run of several processes: their number, and every rank's generator state (rank
  // order). Checkpoints of one process hold 1 and {rng}.
  int64_t world_size = 1;
  std::vector<torch::Tensor> rank_rng;
  // The log interval still open at the checkpoint (the trainer's sums since its last
  // metrics line), so that a resumed run logs the same window as one never stopped.
  std::vector<double> open_interval;
};

void save_training_checkpoint(const std::string& path, model::FuseNet& net,
                              const model::ModelInfo& info, torch::optim::Optimizer& optimizer,
                              const TrainingProgress& state);

struct LoadedCheckpoint {
  model::FuseNet net{nullptr};
  model::ModelInfo info;
  TrainingProgress progress;
};
// Loads model and trainer state; `optimizer_for` is called with the loaded network
// and returns the optimiser whose state is then restored. The model's weights and the
// optimiser's state are mapped onto `device`, whatever device wrote the checkpoint.
// `contents`, when given, are the file's bytes read elsewhere (by rank 0 of a run of
// several processes); errors still name `path`.
LoadedCheckpoint load_training_checkpoint(
    const std::string& path,
    const std::function<torch::optim::Optimizer&(model::FuseNet&)>& optimizer_for,
    const torch::Device& device = torch::kCPU, const std::string* contents = nullptr);

// The iterations done when the training checkpoint at `path` was written (reading it
// whole, so a damaged file is found here).
int64_t checkpoint_iteration(const std::string& path);

// Just the resolved config stored in a training checkpoint.
std::string checkpoint_config(const std::string& path);

}  // namespace mvcnet::train
