// The shipped configs: each reads without unknown keys and carries the paper's settings;
// the strict reader's errors name file and key.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../common/documented_defaults.h"
#include "mvcnet/model/variants.h"
#include "mvcnet/train/config_difference.h"
#include "mvcnet/train/train_config.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;
using config::Config;

train::TrainConfig read(const std::string& relative, const std::vector<std::string>& sets = {}) {
  auto c = Config::load(std::string(MVCNET_SOURCE_DIR) + "/configs/" + relative);
  for (const auto& s : sets) c.set(s);
  auto t = train::read_train_config(c.root());
  c.check_all_read();
  return t;
}

TEST(TrainConfig, EveryShippedConfigReadsCleanly) {
  int n = 0;
  for (const auto& dir : {"", "demo", "study"})
    for (const auto& e : fs::directory_iterator(fs::path(MVCNET_SOURCE_DIR) / "configs" / dir)) {
      const std::string name = e.path().filename().string();
      // Fragments other configs name under base: (schedules), and the tracker's and the
      // map's configs (their own tests read them).
      if (e.path().extension() != ".yaml" || name == "track.yaml" || name == "map.yaml" ||
          name == "common.yaml" || name == "finetune.yaml")
        continue;
      SCOPED_TRACE(e.path().string());
      // base.yaml lists no training data: a run names its own.
      EXPECT_NO_THROW(read((fs::path(dir) / name).string(),
                           name == "base.yaml" ? std::vector<std::string>{"data.train=[x]"}
                                               : std::vector<std::string>{}));
      ++n;
    }
  EXPECT_EQ(n, 15);  // base, five variants; the demo's pretraining and two models; the study's
                     // pretraining and five models
}

// The study's protocol (issue 16): every model fine-tuned from the one pretraining for the
// same iterations, on the world the demo uses; the demo's models start from the demo's.
TEST(TrainConfig, TheStudyFineTunesEveryVariantFromOnePretrainingAlike) {
  const auto pretrain = read("study/pretrain.yaml");
  EXPECT_EQ(pretrain.init, "");
  EXPECT_EQ(pretrain.info.variant, "mono");
  for (const char* v :
       {"fusenet_sf3", "mvcnet_mono", "mvcnet_augment", "mvcnet_bayesian", "mvcnet_maxpool"}) {
    SCOPED_TRACE(v);
    const auto c = read(std::string("study/") + v + ".yaml");
    EXPECT_EQ(c.init, "runs/study/pretrain/checkpoints/last.pt");
    EXPECT_EQ(c.iterations, 600);
    EXPECT_EQ(c.info.options.width, pretrain.info.options.width);
    EXPECT_EQ(c.info.width, pretrain.info.width);
    EXPECT_EQ(c.train, std::vector<std::string>{"runs/study/track"});
    EXPECT_TRUE(c.val.empty()) << "the test rooms choose no model";
    EXPECT_EQ(c.info.variant, read(std::string(v) + ".yaml").info.variant);
  }
  for (const char* v : {"fusenet_sf3", "mvcnet_maxpool"})
    EXPECT_EQ(read(std::string("demo/") + v + ".yaml").init,
              "runs/demo/pretrain/checkpoints/last.pt");
  EXPECT_EQ(read("demo/pretrain.yaml").iterations, pretrain.iterations);
}

TEST(TrainConfig, BaseYamlDocumentsExactlyTheCodeDefaults) {
  const std::string file = std::string(MVCNET_SOURCE_DIR) + "/configs/base.yaml";
  auto c = Config::load(file);
  c.set("data.train=[x]");  // base.yaml names no data; the fallback recorded is still []
  train::read_train_config(c.root());
  EXPECT_NO_THROW(c.check_all_read());
  expect_documents_defaults(YAML::LoadFile(file), c, file);
}

TEST(TrainConfig, BaseYamlListsTheVariantsOfTheTable) {
  std::ifstream in(std::string(MVCNET_SOURCE_DIR) + "/configs/base.yaml");
  std::string line, names;
  for (const auto& v : model::variants())
    names += (names.empty() ? "" : " | ") + std::string(v.name);
  bool found = false;
  while (std::getline(in, line))
    if (line.find("variant:") != std::string::npos)
      found = line.find("# " + names) != std::string::npos;
  EXPECT_TRUE(found) << "configs/base.yaml's model.variant comment should read '# " << names << "'";
}

TEST(TrainConfig, MultiViewVariantsNeedFramesAsTheTableSays) {
  for (const auto& v : model::variants()) {
    SCOPED_TRACE(v.name);
    const std::vector<std::string> sets{std::string("model.variant=") + v.name,
                                        "data.frames_per_sequence=0", "data.augment=false"};
    if (v.needs_frames)
      EXPECT_THROW(read("mvcnet_maxpool.yaml", sets), config::ConfigError);
    else
      EXPECT_NO_THROW(read("mvcnet_maxpool.yaml", sets));
  }
}

TEST(TrainConfig, VariantsCarryThePaperSettings) {
  for (const char* v :
       {"fusenet_sf3", "mvcnet_mono", "mvcnet_augment", "mvcnet_bayesian", "mvcnet_maxpool"}) {
    SCOPED_TRACE(v);
    const auto c = read(std::string(v) + ".yaml");
    EXPECT_EQ(c.lr, 1e-3);
    EXPECT_EQ(c.momentum, 0.9);
    EXPECT_EQ(c.weight_decay, 5e-4);
    EXPECT_EQ(c.lr_decay, 0.9);
    EXPECT_EQ(c.lr_step, 30000);
    EXPECT_EQ(c.info.width, 320);
    EXPECT_EQ(c.info.height, 240);
    EXPECT_EQ(c.info.options.width, 1.0);
    EXPECT_EQ(c.info.options.fused_blocks, 3);
    EXPECT_EQ(c.info.options.num_classes, 13);
    const bool multi = std::string(v).rfind("mvcnet_", 0) == 0 && std::string(v) != "mvcnet_mono";
    EXPECT_EQ(c.sampler.frames_per_sequence, multi ? 2 : 0);
    EXPECT_EQ(c.sampler.sequences_per_batch * (1 + c.sampler.frames_per_sequence), 6);
    EXPECT_EQ(c.loader.augment, !multi);
    EXPECT_EQ(c.sampler.pool_growth, 10);
    EXPECT_EQ(c.sampler.growth_every, 5);
  }
  EXPECT_EQ(read("fusenet_sf3.yaml").scale_weights, (std::vector<double>{0, 0, 0, 0, 1}));
  EXPECT_EQ(read("mvcnet_mono.yaml").scale_weights, (std::vector<double>{1, 1, 1, 1, 1}));
  EXPECT_EQ(read("mvcnet_maxpool.yaml").info.variant, "maxpool");
  EXPECT_EQ(read("mvcnet_maxpool.yaml", {"data.classes=nyu40"}).info.options.num_classes, 40);
}

// --resume compares the checkpoint's resolved config with today's: values named; a run
// written before train.memory_format existed trained NCHW and resumes only so.
TEST(TrainConfig, ResumeDifferencesNameTheKeyAndBothValues) {
  const std::string before = "train:\n  lr: 0.01\n  iterations: 10\n";
  EXPECT_EQ(train::config_difference(before, "train:\n  lr: 0.01\n  iterations: 20\n"), "");
  EXPECT_EQ(train::config_difference(before, "train:\n  lr: 0.02\n  iterations: 10\n"),
            "key 'train.lr': 0.01 in the run, 0.02 now");
  EXPECT_EQ(train::config_difference(
                before, "train:\n  lr: 0.01\n  iterations: 10\n  memory_format: channels_last\n"),
            "key 'train.memory_format': contiguous in the run, channels_last now");
  EXPECT_EQ(train::config_difference(
                before, "train:\n  lr: 0.01\n  iterations: 10\n  memory_format: contiguous\n"),
            "");
  // model.init (issue 16): a run written before it started from scratch.
  EXPECT_EQ(train::config_difference("model:\n  width: 1\n", "model:\n  width: 1\n  init: \"\"\n"),
            "");
  EXPECT_EQ(train::config_difference("model:\n  width: 1\n", "model:\n  width: 1\n  init: a.pt\n"),
            "key 'model.init': \"\" in the run, a.pt now");
  EXPECT_EQ(train::config_difference("a: [1, 2]\n", "a: [1, 3]\n"),
            "key 'a': [1, 2] in the run, [1, 3] now");
  EXPECT_EQ(train::config_difference("a: 1\n", "b: 1\n"), "key 'a': 1 in the run, (absent) now");
}

TEST(TrainConfig, LearningRateSchedule) {
  auto c = read("mvcnet_maxpool.yaml");
  EXPECT_DOUBLE_EQ(train::learning_rate(c, 1), 1e-3);
  EXPECT_DOUBLE_EQ(train::learning_rate(c, 30000), 1e-3);
  EXPECT_DOUBLE_EQ(train::learning_rate(c, 30001), 0.9e-3);
  EXPECT_DOUBLE_EQ(train::learning_rate(c, 60001), 0.81e-3);
}

TEST(TrainConfig, InconsistentSettingsAreErrorsNamingTheKey) {
  auto message = [](const std::string& file, const std::vector<std::string>& sets) {
    try {
      read(file, sets);
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("mvcnet_maxpool.yaml", {"data.frames_per_sequence=0"})
                .find("key 'data.frames_per_sequence' must be at least 1"),
            std::string::npos);
  EXPECT_NE(message("mvcnet_maxpool.yaml", {"data.augment=true"}).find("key 'data.augment'"),
            std::string::npos);
  EXPECT_NE(message("fusenet_sf3.yaml", {"train.scale_weights=[1, 1]"}).find("needs 5 weights"),
            std::string::npos);
  EXPECT_NE(message("fusenet_sf3.yaml", {"model.variant=resnet"})
                .find("must be one of mono, augment, bayesian, maxpool"),
            std::string::npos);
  EXPECT_NE(message("fusenet_sf3.yaml", {"train.lrr=0.1"}).find("unknown key 'train.lrr'"),
            std::string::npos);
  // Devices this build and machine cannot run fail when the config is read, naming the
  // key, the value and what there is (this machine: no CUDA).
  if (!torch::cuda::is_available()) {
    const auto cuda = message("mvcnet_maxpool.yaml", {"train.device=cuda"});
    EXPECT_NE(cuda.find("key 'train.device'"), std::string::npos) << cuda;
    EXPECT_NE(cuda.find("device 'cuda' is not available"), std::string::npos) << cuda;
    EXPECT_NE(cuda.find("no CUDA"), std::string::npos) << cuda;
    EXPECT_NE(cuda.find("this build and machine have cpu"), std::string::npos) << cuda;
  }
  EXPECT_NE(message("fusenet_sf3.yaml", {"train.device=gpu0"}).find("'gpu0' is not a device name"),
            std::string::npos);
  EXPECT_NE(message("fusenet_sf3.yaml", {"train.device=meta"}).find("not meta"), std::string::npos);
  EXPECT_NE(message("fusenet_sf3.yaml", {"train.device=cpu:3"}).find("one CPU device"),
            std::string::npos);
  EXPECT_EQ(message("fusenet_sf3.yaml", {"train.device=cpu"}), "no error");
  EXPECT_NE(message("fusenet_sf3.yaml", {"data.classes=nyu99"}).find("key 'data.classes'"),
            std::string::npos);
  EXPECT_NE(message("fusenet_sf3.yaml", {"model.vgg16=x.pt", "model.width=0.5"})
                .find("needs model.width 1"),
            std::string::npos);
  const auto both = message("fusenet_sf3.yaml", {"model.vgg16=x.pt", "model.init=y.pt"});
  EXPECT_NE(both.find("key 'model.init'"), std::string::npos) << both;
  EXPECT_NE(both.find("key 'model.vgg16' are both set"), std::string::npos) << both;
  // The error names the file that set the key (here the base file).
  EXPECT_NE(message("fusenet_sf3.yaml", {"data.train=[]"}).find("key 'data.train'"),
            std::string::npos);
}

}  // namespace
}  // namespace mvcnet::test
