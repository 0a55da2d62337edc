// A tiny synthetic world (2 scenes of 64x48 frames, sequence files from the true poses)
// and configs for runs of a few iterations on it.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "../common/synthetic_world.h"
#include "mvcnet/config/config.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/model_info.h"
#include "mvcnet/train/train_config.h"
#include "mvcnet/train/trainer.h"

namespace mvcnet::test {

inline const std::filesystem::path& tiny_world() {
  auto o = world_options(2, 24, 64, 48, /*seed=*/5);
  o.keyframe_every = 6;
  o.radius = 6;
  o.test_fraction = 0.5;
  return synthetic_world("train_test_world", o);
}

// A freshly initialised width-0.0625 model for 64x48 frames (seeded), written as a
// checkpoint to `path`; a few training-mode passes give its batch norms non-trivial
// statistics.
inline void write_tiny_model(const std::string& path) {
  torch::manual_seed(3);
  model::ModelInfo info;
  info.options.width = 0.0625;
  info.class_names = model::nyu13_class_names();
  info.width = 64;
  info.height = 48;
  model::FuseNet net(info.options);
  for (int i = 0; i < 2; ++i)
    net->forward(torch::rand({2, 3, 48, 64}), torch::rand({2, 1, 48, 64}) * 3 + 0.5);
  model::save_model_checkpoint(path, net, info);
}

// Every parameter and buffer of two checkpoints, bit for bit.
inline void expect_same_weights(const std::filesystem::path& a, const std::filesystem::path& b) {
  auto [na, ia] = model::load_model_checkpoint(a.string());
  auto [nb, ib] = model::load_model_checkpoint(b.string());
  const auto pa = na->named_parameters(), pb = nb->named_parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (const auto& p : pa) EXPECT_TRUE(torch::equal(p.value(), pb[p.key()])) << p.key();
  const auto ba = na->named_buffers(), bb = nb->named_buffers();
  for (const auto& p : ba) EXPECT_TRUE(torch::equal(p.value(), bb[p.key()])) << p.key();
}

// A config file for `variant` writing into `out`, plus --set style overrides.
inline train::TrainConfig tiny_config(const std::filesystem::path& out, const std::string& variant,
                                      const std::vector<std::string>& sets,
                                      std::string* yaml = nullptr) {
  const auto file = out.parent_path() / (out.filename().string() + ".yaml");
  std::filesystem::create_directories(out.parent_path());
  const bool multi = variant != "mono";
  std::ofstream(file) << "base: " << MVCNET_SOURCE_DIR << "/configs/base.yaml\n"
                      << "run: {name: tiny, output: " << out.string() << "}\n"
                      << "model: {variant: " << variant << ", width: 0.0625, dropout: 0.2}\n"
                      << "data:\n  width: 64\n  height: 48\n  train: [" << tiny_world().string()
                      << "]\n  train_split: train\n  val: [" << tiny_world().string()
                      << "]\n  val_split: test\n  sequences_per_batch: 2\n"
                      << "  frames_per_sequence: " << (multi ? 1 : 0) << "\n"
                      << "  augment: " << (multi ? "false" : "true") << "\n"
                      << "train: {iterations: 6, lr: 0.01, log_every: 2, val_every: 3, "
                         "checkpoint_every: 3, threads: 2}\n";
  auto c = config::Config::load(file.string());
  for (const auto& s : sets) c.set(s);
  auto t = train::read_train_config(c.root());
  c.check_all_read();
  if (yaml) *yaml = c.to_yaml();
  return t;
}

// A fresh (removed) folder `name` under the temporary folder `suite`.
inline std::filesystem::path fresh_run_dir(const std::string& suite, const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / suite / name;
  std::filesystem::remove_all(d);
  return d;
}

// Trains `c` in this process, quietly; `stop_after` > 0 stops early with a checkpoint.
inline train::TrainResult run(const train::TrainConfig& c, const std::string& yaml,
                              bool resume = false, int64_t stop_after = 0) {
  train::TrainOptions o;
  o.config_yaml = yaml;
  o.resume = resume;
  o.stop_after = stop_after;
  o.progress = false;
  return train::train(c, o);
}

}  // namespace mvcnet::test
