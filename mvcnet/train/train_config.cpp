#include "mvcnet/train/train_config.h"

#include <algorithm>

#include <cmath>

#include "mvcnet/dist/world.h"
#include "mvcnet/eval/class_names.h"
#include "mvcnet/model/device.h"
#include "mvcnet/model/variants.h"

namespace mvcnet::train {

// Every key's fallback is the struct's default (so configs/base.yaml can be checked
// against them); ranges guard against values no run means.
TrainConfig read_train_config(config::Section root) {
  TrainConfig c;
  auto run = root.section("run");
  c.name = run.text("name", c.name);
  if (c.name.empty()) throw config::ConfigError(run.where("name") + " must not be empty");
  c.output = run.text("output", c.output);
  if (c.output.empty()) c.output = "runs/" + c.name;

  auto m = root.section("model");
  auto& o = c.info.options;
  c.info.variant = m.choice("variant", c.info.variant, model::variant_names());
  o.width = m.number("width", o.width, 1e-3, 4.0);
  o.fused_blocks = m.integer("fused_blocks", int(o.fused_blocks), 1, 5);
  o.dropout = m.number("dropout", o.dropout, 0, 0.99);
  o.depth_normalization = model::depth_normalization_from_string(m.choice(
      "depth_normalization", model::to_string(o.depth_normalization), {"scale", "minmax"}));
  o.max_depth = m.number("max_depth", o.max_depth, 1e-3, 1e4);
  c.info.occlusion_tol = m.number("occlusion_tol", c.info.occlusion_tol, 0, 10);
  c.sync_bn = m.choice("sync_bn", c.sync_bn, {"auto", "true", "false"});
  c.batch_norm = m.choice("batch_norm", c.batch_norm, {"batch", "frozen"});
  if (c.batch_norm == "frozen" && c.sync_bn == "true")
    throw config::ConfigError(m.where("batch_norm") + " is frozen but " + m.where("sync_bn") +
                              " is true: frozen batch norm has no batch statistics to synchronise");
  c.keyframe_loss = m.boolean("keyframe_loss", c.keyframe_loss);
  if (c.keyframe_loss && c.info.variant != "bayesian" && c.info.variant != "maxpool")
    throw config::ConfigError(m.where("keyframe_loss") +
                              " is for variants bayesian and maxpool; '" + c.info.variant +
                              "' supervises the keyframe's own scores already");
  c.vgg16 = m.text("vgg16", c.vgg16);
  if (!c.vgg16.empty() && o.width != 1.0)
    throw config::ConfigError(m.where("vgg16") + " needs model.width 1 (VGG16's channels)");
  c.init = m.text("init", c.init);
  c.init_where = m.where("init");
  if (c.batch_norm == "frozen" && c.init.empty())
    throw config::ConfigError(m.where("batch_norm") +
                              " is frozen but model.init is empty: frozen batch norm keeps the "
                              "running statistics of the weights it starts from (a trained "
                              "network; VGG16 has none)");
  if (!c.init.empty() && !c.vgg16.empty())
    throw config::ConfigError(m.where("init") + " and " + m.where("vgg16") +
                              " are both set: the weights come from one of them");

  auto d = root.section("data");
  c.classes = d.text("classes", c.classes);
  try {
    c.info.class_names = eval::class_names_from(c.classes);
  } catch (const std::exception& e) {
    throw config::ConfigError(d.where("classes") + ": " + e.what());
  }
  o.num_classes = int64_t(c.info.class_names.size());
  c.info.width = d.integer("width", int(c.info.width), 16, 8192);
  c.info.height = d.integer("height", int(c.info.height), 16, 8192);
  c.train = d.texts("train", c.train);
  if (c.train.empty()) throw config::ConfigError(d.where("train") + " must list sequence folders");
  c.val = d.texts("val", c.val);
  c.train_split = d.text("train_split", c.train_split);
  c.val_split = d.text("val_split", c.val_split);
  if (c.val.empty() && !c.val_split.empty())
    throw config::ConfigError(d.where("val_split") +
                              " is set but data.val lists no folders: validation would be off");
  c.val_limit = d.integer("val_limit", int(c.val_limit), 0, 1000000);
  auto& s = c.sampler;
  s.sequences_per_batch = d.integer("sequences_per_batch", int(s.sequences_per_batch), 1, 1024);
  s.frames_per_sequence = d.integer("frames_per_sequence", int(s.frames_per_sequence), 0, 64);
  s.initial_pool = d.integer("initial_pool", int(s.initial_pool), 1, 100000);
  s.pool_growth = d.integer("pool_growth", int(s.pool_growth), 0, 100000);
  s.growth_every = d.integer("growth_every", int(s.growth_every), 1, 100000);
  auto& l = c.loader;
  l.workers = d.integer("workers", l.workers, 1, 64);
  l.prefetch = d.integer("prefetch", l.prefetch, 1, 256);
  l.augment = d.boolean("augment", l.augment);
  l.augment_options.scale_min =
      d.number("augment_scale_min", l.augment_options.scale_min, 0.1, 1.0);
  l.augment_options.scale_max =
      d.number("augment_scale_max", l.augment_options.scale_max, 1.0, 10.0);
  l.augment_options.mirror = d.boolean("augment_mirror", l.augment_options.mirror);
  if (l.augment && s.frames_per_sequence > 0)
    throw config::ConfigError(d.where("augment") +
                              " is for single-view training (frames_per_sequence 0): multi-view "
                              "batches need the true geometry");
  if (model::variant(c.info.variant).needs_frames && s.frames_per_sequence == 0)
    throw config::ConfigError(d.where("frames_per_sequence") + " must be at least 1 for variant '" +
                              c.info.variant + "'");

  auto t = root.section("train");
  c.iterations = t.integer("iterations", int(c.iterations), 1, 1000000000);
  c.optimizer = t.choice("optimizer", c.optimizer, {"sgd", "adam"});
  c.lr = t.number("lr", c.lr, 1e-12, 1e6);
  c.momentum = t.number("momentum", c.momentum, 0, 0.9999);
  c.weight_decay = t.number("weight_decay", c.weight_decay, 0, 1);
  c.lr_decay = t.number("lr_decay", c.lr_decay, 1e-6, 1);
  c.lr_step = t.integer("lr_step", int(c.lr_step), 1, 1000000000);
  c.scale_weights = t.numbers("scale_weights", c.scale_weights, 0, 1e3);
  if (std::all_of(c.scale_weights.begin(), c.scale_weights.end(), [](double w) { return w == 0; }))
    throw config::ConfigError(t.where("scale_weights") +
                              " are all 0: no scale would be supervised");
  if (c.scale_weights.size() != 5)
    throw config::ConfigError(t.where("scale_weights") + " needs 5 weights (coarse to fine), got " +
                              std::to_string(c.scale_weights.size()));
  c.class_weights = t.choice("class_weights", c.class_weights, {"none", "median_frequency"});
  c.seed = uint64_t(t.integer("seed", int(c.seed), 0, 2147483647));
  c.log_every = t.integer("log_every", int(c.log_every), 1, 1000000000);
  c.val_every = t.integer("val_every", int(c.val_every), 1, 1000000000);
  c.checkpoint_every = t.integer("checkpoint_every", int(c.checkpoint_every), 1, 1000000000);
  c.stopping.patience = t.integer("early_stop_patience", int(c.stopping.patience), 0, 1000000);
  c.stopping.min_delta = t.number("early_stop_min_delta", c.stopping.min_delta, 0, 1);
  if (c.stopping.patience > 0 && c.val.empty())
    throw config::ConfigError(t.where("early_stop_patience") +
                              " stops on the validation mIoU, but data.val lists no folders");
  // A device this build and machine cannot run is refused here, naming the key, rather
  // than at the first step.
  c.device = t.text("device", c.device);
  try {
    model::parse_device(c.device);
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(t.where("device") + ": " + e.what());
  }
  c.dtype = t.choice("dtype", c.dtype, {"float32", "float64"});
  c.memory_format = t.choice("memory_format", c.memory_format, {"contiguous", "channels_last"});
  c.threads = t.integer("threads", c.threads, 0, 1024);
  c.dist_backend = t.choice("dist_backend", c.dist_backend, {"auto", "gloo", "nccl"});
  try {
    dist::resolve_backend(c.dist_backend, model::parse_device(c.device));
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(t.where("dist_backend") + ": " + e.what());
  }
  c.dist_timeout_s = t.number("dist_timeout_s", c.dist_timeout_s, 1, 86400 * 7);
  c.sampler.seed = c.seed;
  c.loader.seed = c.seed;
  c.info.validate();
  return c;
}

double learning_rate(const TrainConfig& c, int64_t it) {
  return c.lr * std::pow(c.lr_decay, double((it - 1) / c.lr_step));
}

}  // namespace mvcnet::train
