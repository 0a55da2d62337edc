// mvcnet-train's job: a variant trained from a TrainConfig into its run folder (by one
// process, or data-parallel by several under the torchrun contract, mvcnet/dist):
//   config.resolved.yaml, metrics.jsonl (one JSON object per log interval and per
//   validation), curves.png, checkpoints/last.pt and checkpoints/best.pt (by validation
//   mIoU), summary.json, and model.pt (TorchScript, from the best checkpoint, or the
//   last one when nothing was validated).
#pragma once

#include <torch/optim/optimizer.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mvcnet/data/batch_loader.h"
#include "mvcnet/dist/gradient_buckets.h"
#include "mvcnet/dist/world.h"
#include "mvcnet/io/folder_lock.h"
#include "mvcnet/model/mvcnet.h"
#include "mvcnet/train/train_config.h"
#include "mvcnet/train/training_checkpoint.h"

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
  std::string stop_reason;  // fixed | plateau | cap once finished (train/early_stopping.h)
  double seconds = 0;       // this process
};

// A non-finite loss: training stops, the last checkpoint written before stays.
struct TrainingDiverged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Everything a run carries from one step to the next; a checkpoint restores all of it.
struct TrainerState {
  model::FuseNet net{nullptr};
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  TrainingProgress progress;  // iteration, sampler position, RNG, best score, history
};

// One optimisation step's numbers, or their sums over a log interval.
struct StepStats {
  int64_t steps = 0;
  double loss = 0;
  std::vector<double> scale_losses;   // coarse to fine
  int64_t correct = 0, labelled = 0;  // finest-scale keyframe pixels
  int64_t images = 0;
  double seconds = 0;
  double allreduce_seconds = 0;  // gradient averaging (several processes)
  void add(const StepStats& step);
  // As numbers, for the checkpoint (TrainingProgress::open_interval); {} is no steps.
  std::vector<double> pack() const;
  static StepStats unpack(const std::vector<double>& numbers);
};

// The run as named duties. In a run of several processes every rank trains on its share
// of each batch (data::share_of) with averaged gradients; rank 0 alone writes the run
// folder (config, metrics, checkpoints, curves, export), validation is sharded over the
// ranks with the confusion matrices summed. The device is decided once (train.device).
class Trainer {
 public:
  Trainer(const TrainConfig& config, const TrainOptions& options);
  ~Trainer();
  TrainResult run();

 private:
  void prepare_run_folder();
  void load_data();
  void share_checkpoint();  // rank 0's --resume checkpoint to every rank
  void build();             // this rank's model, optimiser and loader (no collectives)
  void synchronise();       // rank 0's weights and buffers to every rank; per-rank generators
  StepStats step(int64_t iteration);
  void log(int64_t iteration, double lr);
  bool validate(int64_t iteration);  // true when this is the best score so far
  void checkpoint(int64_t iteration, bool best, int64_t last_iteration);
  void export_model();
  void append_metrics(const std::string& json_line);
  std::string last_good_checkpoint() const;
  // Runs `phase` on this rank and makes every rank agree on its outcome (dist::World).
  void together(const std::string& what, const std::function<void()>& phase);

  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  const TrainConfig config_;
  const TrainOptions options_;
  const dist::Environment env_;
  const torch::Device device_;  // train.device; "cuda" means each rank's own (LOCAL_RANK)
  const torch::Dtype dtype_;    // of the weights and the batches' images (train.dtype)
  std::shared_ptr<dist::World> world_;
  bool sync_bn_ = false;
  std::string out_, last_path_, best_path_;
  std::optional<io::FolderLock> lock_;  // rank 0: run.output, held for the run
  std::string resume_bytes_;            // rank 0: checkpoints/last.pt, read for --resume
  int64_t best_on_disk_ = 0;            // rank 0, --resume: the iteration of checkpoints/best.pt
  std::unique_ptr<data::SequenceDataset> train_set_, val_set_;
  std::unique_ptr<data::FrameSampler> sampler_;
  std::unique_ptr<data::BatchLoader> loader_;
  model::MVCNet mvcnet_{nullptr};
  std::unique_ptr<dist::GradientBuckets> buckets_;
  TrainerState state_;
  StepStats interval_;  // summed since the last log
  std::string note_;    // the progress bar's last metrics
};

TrainResult train(const TrainConfig& config, const TrainOptions& options);

// The run folder's checks, writing nothing: run.output is no input folder, is not held
// by another process, and holds no other run (a fresh run) or this run's last.pt
// (--resume). The trainer's rank 0 applies them when it claims the folder; the --nproc
// launcher before it creates run.output/logs. Returns the entries a fresh run replaces
// (what a run that stopped before its first checkpoint left).
// `check_lock` false: the caller holds the lock itself.
std::vector<std::filesystem::path> check_run_folder(const TrainConfig& config, bool resume,
                                                    bool check_lock = true);

// Throws TrainingDiverged naming the iteration and the first scale (0 = 1/16 ... 4 = 1/1)
// whose loss is NaN or infinite.
void check_finite_losses(int64_t iteration, const std::vector<double>& scale_losses,
                         const std::string& last_checkpoint);

}  // namespace mvcnet::train
