#include "mvcnet/train/train_config.h"

#include <cmath>

#include "mvcnet/eval/class_names.h"
#include "mvcnet/model/mvcnet.h"

namespace mvcnet::train {

TrainConfig read_train_config(config::Section root) {
  TrainConfig c;
  auto run = root.section("run");
  c.name = run.text("name", "run");
  c.output = run.text("output", "runs/" + c.name);
  if (c.output.empty()) throw config::ConfigError(run.where("output") + " must not be empty");

  auto m = root.section("model");
  auto& o = c.info.options;
  c.info.variant = m.choice("variant", "mono", {"mono", "augment", "bayesian", "maxpool"});
  o.width = m.number("width", 1.0, 1e-3, 4.0);
  o.fused_blocks = m.integer("fused_blocks", 3, 1, 5);
  o.dropout = m.number("dropout", 0.5, 0, 0.99);
  o.depth_normalization = model::depth_normalization_from_string(
      m.choice("depth_normalization", "scale", {"scale", "minmax"}));
  o.max_depth = m.number("max_depth", 10.0, 1e-3, 1e4);
  c.info.occlusion_tol = m.number("occlusion_tol", 0.05, 0, 10);
  c.vgg16 = m.text("vgg16", "");
  if (!c.vgg16.empty() && o.width != 1.0)
    throw config::ConfigError(m.where("vgg16") + " needs model.width 1 (VGG16's channels)");

  auto d = root.section("data");
  const std::string classes = d.text("classes", "nyu13");
  try {
    c.info.class_names = eval::class_names_from(classes);
  } catch (const std::exception& e) {
    throw config::ConfigError(d.where("classes") + ": " + e.what());
  }
  o.num_classes = int64_t(c.info.class_names.size());
  c.info.width = d.integer("width", 320, 16, 8192);
  c.info.height = d.integer("height", 240, 16, 8192);
  c.train = d.texts("train", {});
  if (c.train.empty()) throw config::ConfigError(d.where("train") + " must list sequence folders");
  c.val = d.texts("val", {});
  c.train_split = d.text("train_split", "");
  c.val_split = d.text("val_split", "");
  c.val_limit = d.integer("val_limit", 0, 0, 1000000);
  auto& s = c.sampler;
  s.sequences_per_batch = d.integer("sequences_per_batch", 2, 1, 1024);
  s.frames_per_sequence = d.integer("frames_per_sequence", 2, 0, 64);
  s.initial_pool = d.integer("initial_pool", 10, 1, 100000);
  s.pool_growth = d.integer("pool_growth", 10, 0, 100000);
  s.growth_every = d.integer("growth_every", 5, 1, 100000);
  c.loader.workers = d.integer("workers", 2, 1, 64);
  c.loader.prefetch = d.integer("prefetch", 4, 1, 256);
  c.loader.augment = d.boolean("augment", false);
  c.loader.augment_options.scale_min = d.number("augment_scale_min", 0.8, 0.1, 1.0);
  c.loader.augment_options.scale_max = d.number("augment_scale_max", 1.2, 1.0, 10.0);
  c.loader.augment_options.mirror = d.boolean("augment_mirror", true);
  if (c.loader.augment && s.frames_per_sequence > 0)
    throw config::ConfigError(d.where("augment") +
                              " is for single-view training (frames_per_sequence 0): multi-view "
                              "batches need the true geometry");
  const bool multi = c.info.variant != "mono";
  if (multi && s.frames_per_sequence == 0)
    throw config::ConfigError(d.where("frames_per_sequence") + " must be at least 1 for variant '" +
                              c.info.variant + "'");

  auto t = root.section("train");
  c.iterations = t.integer("iterations", 1000, 1, 1000000000);
  c.optimizer = t.choice("optimizer", "sgd", {"sgd", "adam"});
  c.lr = t.number("lr", 1e-3, 1e-12, 1e6);
  c.momentum = t.number("momentum", 0.9, 0, 0.9999);
  c.weight_decay = t.number("weight_decay", 5e-4, 0, 1);
  c.lr_decay = t.number("lr_decay", 0.9, 1e-6, 1);
  c.lr_step = t.integer("lr_step", 30000, 1, 1000000000);
  c.scale_weights = t.numbers("scale_weights", c.scale_weights, 0, 1e3);
  if (c.scale_weights.size() != 5)
    throw config::ConfigError(t.where("scale_weights") + " needs 5 weights (coarse to fine), got " +
                              std::to_string(c.scale_weights.size()));
  c.class_weights = t.choice("class_weights", "none", {"none", "median_frequency"});
  c.seed = uint64_t(t.integer("seed", 0, 0, 2147483647));
  c.log_every = t.integer("log_every", 20, 1, 1000000000);
  c.val_every = t.integer("val_every", 1000, 1, 1000000000);
  c.checkpoint_every = t.integer("checkpoint_every", 1000, 1, 1000000000);
  c.device = t.choice("device", "cpu", {"cpu", "cuda"});
  c.threads = t.integer("threads", 0, 0, 1024);
  c.sampler.seed = c.seed;
  c.loader.seed = c.seed;
  c.info.validate();
  return c;
}

double learning_rate(const TrainConfig& c, int64_t it) {
  return c.lr * std::pow(c.lr_decay, double((it - 1) / c.lr_step));
}

}  // namespace mvcnet::train
