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
      // Fragments other configs name under base: (schedules), and the tracker's, the
      // map's and mvcnet-live's configs (their own tests read them).
      if (e.path().extension() != ".yaml" || name == "track.yaml" || name == "map.yaml" ||
          name == "live.yaml" || name == "common.yaml" || name == "finetune.yaml")
        continue;
      SCOPED_TRACE(e.path().string());
      // base.yaml lists no training data: a run names its own.
      EXPECT_NO_THROW(read((fs::path(dir) / name).string(),
                           name == "base.yaml" ? std::vector<std::string>{"data.train=[x]"}
                                               : std::vector<std::string>{}));
      ++n;
    }
  EXPECT_EQ(n, 15);  // base, five variants; the demo's starting network and two models; the study's
                     // starting network and five models
}

// The study's protocol v2 (issue 28): every model fine-tuned from one starting network
// that trained on a world of its own (not the compared rooms), with the same stopping
// rule (N, P, delta, cap), validation on the validation rooms and never the test rooms,
// and batch norm frozen alike; the demo follows the same recipe.
TEST(TrainConfig, TheStudyFineTunesEveryVariantFromOneStartAlikeToConvergence) {
  for (const std::string where : {"study", "demo"}) {
    SCOPED_TRACE(where);
    const auto start = read(where + "/start.yaml");
    EXPECT_EQ(start.init, "");
    EXPECT_EQ(start.info.variant, "mono");
    EXPECT_EQ(start.train, std::vector<std::string>{"runs/" + where + "/start_world"});
    EXPECT_TRUE(start.val.empty()) << "nothing of the compared worlds chooses the start";
    EXPECT_EQ(start.stopping.patience, 0);
    EXPECT_EQ(start.iterations, 2000);
    const std::vector<std::string> models =
        where == "study" ? std::vector<std::string>{"fusenet_sf3", "mvcnet_mono", "mvcnet_augment",
                                                    "mvcnet_bayesian", "mvcnet_maxpool"}
                         : std::vector<std::string>{"fusenet_sf3", "mvcnet_maxpool"};
    for (const auto& v : models) {
      SCOPED_TRACE(v);
      const auto c = read(where + "/" + v + ".yaml");
      EXPECT_EQ(c.init, "runs/" + where + "/start/checkpoints/last.pt");
      EXPECT_EQ(c.iterations, 2000);  // the cap
      EXPECT_EQ(c.val_every, 100);
      EXPECT_EQ(c.stopping.patience, 4);
      EXPECT_DOUBLE_EQ(c.stopping.min_delta, 0.005);
      EXPECT_EQ(c.batch_norm, "frozen");
      EXPECT_FALSE(c.keyframe_loss);
      EXPECT_EQ(c.info.options.width, start.info.options.width);
      EXPECT_EQ(c.info.width, start.info.width);
      EXPECT_EQ(c.train, std::vector<std::string>{"runs/" + where + "/track"});
      EXPECT_EQ(c.train_split, "train");
      EXPECT_EQ(c.val, c.train);
      EXPECT_EQ(c.val_split, "val") << "the test rooms choose no model";
      EXPECT_EQ(c.info.variant, read(v + ".yaml").info.variant);
    }
  }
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
  // Issue 28's keys: a run written before them trained with their defaults.
  const std::string v27 = "model:\n  width: 1\ntrain:\n  lr: 0.01\n";
  EXPECT_EQ(train::config_difference(v27,
                                     "model:\n  width: 1\n  batch_norm: batch\n  keyframe_loss: "
                                     "false\ntrain:\n  lr: 0.01\n  early_stop_patience: 0\n  "
                                     "early_stop_min_delta: 0.0\n"),
            "");
  EXPECT_EQ(train::config_difference(
                v27, "model:\n  width: 1\n  batch_norm: frozen\ntrain:\n  lr: 0.01\n"),
            "key 'model.batch_norm': batch in the run, frozen now");
  // The shipped base.yaml spells the defaults as the table above does.
  {
    auto base = config::Config::load(std::string(MVCNET_SOURCE_DIR) + "/configs/base.yaml");
    base.set("data.train=[x]");
    train::read_train_config(base.root());
    const auto resolved = base.to_yaml();
    auto without = YAML::Load(resolved);
    for (const auto& [section, key] :
         {std::pair{"model", "batch_norm"}, std::pair{"model", "keyframe_loss"},
          std::pair{"train", "early_stop_patience"}, std::pair{"train", "early_stop_min_delta"}})
      without[section].remove(key);
    YAML::Emitter e;
    e << without;
    EXPECT_EQ(train::config_difference(e.c_str(), resolved), "");
  }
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
  EXPECT_NE(message("fusenet_sf3.yaml", {"train.scale_weights=[0, 0, 0, 0, 0]"})
                .find("are all 0: no scale would be supervised"),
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
  // Protocol v2's keys (issue 28).
  const auto kf = message("mvcnet_mono.yaml", {"model.keyframe_loss=true"});
  EXPECT_NE(kf.find("key 'model.keyframe_loss' is for variants bayesian and maxpool"),
            std::string::npos)
      << kf;
  EXPECT_EQ(message("mvcnet_maxpool.yaml", {"model.keyframe_loss=true"}), "no error");
  const auto patience =
      message("demo/start.yaml", {"train.early_stop_patience=3"});  // it validates on nothing
  EXPECT_NE(patience.find("key 'train.early_stop_patience' stops on the validation mIoU"),
            std::string::npos)
      << patience;
  const auto scratch = message("fusenet_sf3.yaml", {"model.batch_norm=frozen"});
  EXPECT_NE(scratch.find("key 'model.batch_norm' is frozen but model.init is empty"),
            std::string::npos)
      << scratch;
  const auto frozen = message("fusenet_sf3.yaml",
                              {"model.batch_norm=frozen", "model.sync_bn=true", "model.init=a.pt"});
  EXPECT_NE(frozen.find("key 'model.batch_norm' is frozen but"), std::string::npos) << frozen;
  EXPECT_NE(message("fusenet_sf3.yaml", {"model.batch_norm=group"}).find("key 'model.batch_norm'"),
            std::string::npos);
  EXPECT_NE(message("fusenet_sf3.yaml", {"train.early_stop_min_delta=2"})
                .find("key 'train.early_stop_min_delta'"),
            std::string::npos);
  // The error names the file that set the key (here the base file).
  EXPECT_NE(message("fusenet_sf3.yaml", {"data.train=[]"}).find("key 'data.train'"),
            std::string::npos);
}

}  // namespace
}  // namespace mvcnet::test
