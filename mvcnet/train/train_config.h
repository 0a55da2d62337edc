// A training run's settings, read strictly from YAML. The defaults below are the
// fallbacks of the reader, and configs/base.yaml documents exactly these values (a test
// compares the two key by key).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mvcnet/config/config.h"
#include "mvcnet/data/batch_loader.h"
#include "mvcnet/data/frame_sampler.h"
#include "mvcnet/model/model_info.h"
#include "mvcnet/train/early_stopping.h"

namespace mvcnet::train {

struct TrainConfig {
  std::string name = "run";  // run name, for logs and reports
  std::string output;        // run folder; empty: runs/<name>
  // model
  model::ModelInfo info;  // architecture, classes, resolution, variant, occlusion tolerance
  std::string vgg16;      // optional ImageNet VGG16 weights (torchvision layout) for the encoders
  // Fine-tuning: every weight and buffer from a checkpoint or plain export
  // (model/weight_init.h); the optimiser and schedule start afresh. Ignored on --resume.
  std::string init;
  std::string init_where;  // "file: key 'model.init'", for errors found when it is read
  // Batch norm while training: "batch" (each batch's statistics, running ones updated) or
  // "frozen" (the running statistics the weights came with, as fine-tuning with small
  // batches does; the affine parameters still learn). Exports are the same either way.
  std::string batch_norm = "batch";
  // Bayesian and MaxPool: also supervise the keyframe's own scores at every scale (the
  // paper's Fig. 2 can be read either way; model::LossOptions::keyframe_loss).
  bool keyframe_loss = false;
  // data
  std::string classes = "nyu13";  // nyu13 | nyu40 | a file of class names (-> info.class_names)
  std::vector<std::string> train, val;  // folders of */sequences/*.yaml, or sequence files
  std::string train_split,
      val_split;          // with splits.yaml in those folders: its scenes of this split
  int64_t val_limit = 0;  // validate on at most this many keyframes (0 = all)
  data::SamplerOptions sampler;
  data::LoaderOptions loader;
  // optimisation (paper Sec. V-A)
  int64_t iterations = 100000;    // the paper's runs: 80k-290k
  std::string optimizer = "sgd";  // "sgd" (the paper's, with momentum) or "adam"
  double lr = 1e-3, momentum = 0.9, weight_decay = 5e-4;
  double lr_decay = 0.9;                             // lr x lr_decay ...
  int64_t lr_step = 30000;                           // ... every lr_step iterations
  std::vector<double> scale_weights{1, 1, 1, 1, 1};  // deep supervision, coarse to fine
  std::string class_weights = "none";                // "none" or "median_frequency"
  uint64_t seed = 0;
  // schedule
  int64_t log_every = 20, val_every = 1000, checkpoint_every = 1000;
  StoppingRule stopping;  // train.early_stop_patience / early_stop_min_delta (0: fixed iterations)
  std::string device = "cpu";  // any device LibTorch parses and this machine has (model/device.h)
  std::string dtype = "float32";  // float32 | float64 (for exactness checks; exports are float32)
  // contiguous (NCHW) | channels_last (NHWC convolutions, model/device.h set_memory_format)
  std::string memory_format = "contiguous";
  int threads = 0;  // 0 = all cores (shared among the processes on a machine)
  // several processes (mvcnet/dist): synchronised batch norm ("auto": on when there are
  // several processes), the c10d backend and the timeout of every collective
  std::string sync_bn = "auto";
  std::string dist_backend = "auto";
  double dist_timeout_s = 300;
};

// Reads every section (run, model, data, train); Config::check_all_read() afterwards
// reports unknown keys. Errors name file, key and the expected value.
TrainConfig read_train_config(config::Section root);

// The learning rate at iteration `it` (1-based): lr * lr_decay^floor((it - 1) / lr_step).
double learning_rate(const TrainConfig& c, int64_t it);

}  // namespace mvcnet::train
