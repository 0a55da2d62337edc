// mvcnet-train end to end on a tiny world: the run folder, exact resumption,
// determinism, divergence, and refusing to overwrite a run.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <vector>

#include <unistd.h>

#include "mvcnet/io/folder_lock.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/predictor.h"
#include "mvcnet/train/trainer.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

fs::path run_dir(const std::string& name) { return fresh_run_dir("mvcnet_trainer_test", name); }

int count_lines(const fs::path& f) {
  std::ifstream in(f);
  int n = 0;
  for (std::string l; std::getline(in, l);) {
    EXPECT_NO_THROW(YAML::Load(l)) << l;  // every line is one JSON object
    ++n;
  }
  return n;
}

TEST(Trainer, RunFolderHoldsEverythingAndTheExportMatchesTheBestCheckpoint) {
  const auto out = run_dir("outputs");
  std::string yaml;
  const auto c = tiny_config(out, "mono", {}, &yaml);
  const auto r = run(c, yaml);
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(r.iteration, 6);
  for (const char* f : {"config.resolved.yaml", "checkpoints/last.pt", "checkpoints/best.pt",
                        "metrics.jsonl", "curves.png", "model.pt", "summary.json"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  // 3 training log lines (every 2 iterations) + 2 validations (3 and 6).
  EXPECT_EQ(count_lines(out / "metrics.jsonl"), 5);
  EXPECT_EQ(YAML::LoadFile((out / "config.resolved.yaml").string())["train"]["lr"].as<double>(),
            0.01);
  // model.pt (frozen) is the best checkpoint (run as the C++ module), exported.
  auto script = model::Predictor::load((out / "model.pt").string());
  auto ckpt = model::Predictor::load((out / "checkpoints/best.pt").string(), torch::kCPU,
                                     model::InferenceGraph::plain);
  EXPECT_EQ(script->graph(), model::InferenceGraph::frozen);
  EXPECT_EQ(script->kind(), "torchscript");
  EXPECT_EQ(ckpt->kind(), "checkpoint");
  const auto rgb = torch::rand({2, 3, 48, 64}), depth = torch::rand({2, 1, 48, 64}) * 3 + 0.5;
  EXPECT_TRUE(torch::allclose(script->scores(rgb, depth), ckpt->scores(rgb, depth), 1e-5, 1e-4));
  const auto summary = YAML::LoadFile((out / "summary.json").string());
  EXPECT_EQ(summary["iterations"].as<int>(), 6);
  EXPECT_EQ(summary["best_iteration"].as<int>(), r.best_iteration);
  // Provenance: the project's version and the hash of the resolved config it trained.
  EXPECT_EQ(summary["provenance"]["version"].as<std::string>(), io::project_version());
  EXPECT_EQ(summary["provenance"]["config_hash"].as<std::string>().size(), 16u);
}

TEST(Trainer, ResumingAfterAStopGivesTheWeightsOfAnUninterruptedRun) {
  for (const auto& [variant, sets] : {std::pair<std::string, std::vector<std::string>>{"mono", {}},
                                      {"maxpool", {}},
                                      {"mono", {"train.optimizer=adam", "train.lr=0.001"}}}) {
    const std::string tag = variant + (sets.empty() ? "" : "_adam");
    SCOPED_TRACE(tag);
    const auto straight = run_dir("straight_" + tag);
    const auto stopped = run_dir("stopped_" + tag);
    std::string y1, y2;
    run(tiny_config(straight, variant, sets, &y1), y1);
    const auto c2 = tiny_config(stopped, variant, sets, &y2);
    const auto part = run(c2, y2, false, /*stop_after=*/4);  // checkpoint at 4, "killed"
    EXPECT_FALSE(part.finished);
    EXPECT_EQ(part.iteration, 4);
    EXPECT_FALSE(fs::exists(stopped / "model.pt"));
    const auto rest = run(c2, y2, /*resume=*/true);
    EXPECT_TRUE(rest.finished);
    expect_same_weights(straight / "checkpoints/last.pt", stopped / "checkpoints/last.pt");
    expect_same_weights(straight / "checkpoints/best.pt", stopped / "checkpoints/best.pt");
    EXPECT_EQ(count_lines(straight / "metrics.jsonl"), count_lines(stopped / "metrics.jsonl"));
  }
}

TEST(Trainer, ResumeChecksTheConfigAndARunIsNotOverwritten) {
  const auto out = run_dir("guard");
  std::string yaml;
  const auto c = tiny_config(out, "mono", {}, &yaml);
  run(c, yaml, false, 3);
  try {
    run(c, yaml);  // not --resume
    FAIL() << "overwrote a run";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("pass --resume"), std::string::npos) << e.what();
  }
  std::string other;
  const auto c_lr = tiny_config(out, "mono", {"train.lr=0.02"}, &other);
  try {
    run(c_lr, other, true);
    FAIL() << "resumed with another lr";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("key 'train.lr'"), std::string::npos) << e.what();
  }
  std::string longer;
  const auto c_long = tiny_config(out, "mono", {"train.iterations=7"}, &longer);
  EXPECT_EQ(run(c_long, longer, true).iteration, 7);  // more iterations is fine
  const auto fresh = run_dir("fresh");
  EXPECT_THROW(run(tiny_config(fresh, "mono", {}, &yaml), yaml, true), std::runtime_error);
}

// Issue 29: a folder given twice weighed its keyframes double, and labels beyond the
// class list ended in "median_frequency_weights: no class is present".
TEST(Trainer, TrainingDataThatRepeatsKeyframesOrOutrunsTheClassesIsRefused) {
  const auto out = run_dir("repeats");
  std::string yaml;
  auto message = [&](const train::TrainConfig& c) {
    try {
      run(c, yaml);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("trained");
  };
  const std::string world = tiny_world().string();
  auto twice =
      message(tiny_config(out, "mono", {"data.train=[" + world + ", " + world + "]"}, &yaml));
  EXPECT_NE(twice.find("data.train: "), std::string::npos) << twice;
  EXPECT_NE(twice.find("each keyframe is trained on once"), std::string::npos) << twice;
  const auto classes = out.parent_path() / "three_classes.txt";
  std::ofstream(classes) << "bed\nbooks\nceiling\n";
  auto few =
      message(tiny_config(run_dir("few"), "mono", {"data.classes=" + classes.string()}, &yaml));
  EXPECT_NE(few.find("the keyframe's labels reach"), std::string::npos) << few;
  EXPECT_NE(few.find("has 3 classes"), std::string::npos) << few;
  // Every label void: refused, not trained at a loss of 0 and exported.
  const auto void_world = out.parent_path() / "void_world";
  fs::remove_all(void_world);
  fs::copy(tiny_world(), void_world, fs::copy_options::recursive);
  for (const auto& e : fs::recursive_directory_iterator(void_world))
    if (e.path().parent_path().filename() == "label")
      io::write_png(e.path().string(), cv::Mat(48, 64, CV_8U, cv::Scalar(0)));
  auto none = message(tiny_config(
      run_dir("void"), "mono",
      {"data.train=[" + void_world.string() + "]", "data.val=[]", "data.val_split=\"\""}, &yaml));
  EXPECT_NE(none.find("hold no labelled pixel"), std::string::npos) << none;
}

// model.init: a MaxPool run fine-tuned from a Mono run starts from its weights (with a
// learning rate of 1e-12 one step leaves them within 1e-9), at iteration 1 with a fresh
// optimiser; a network of another width is refused naming the key and the tensor.
TEST(Trainer, FineTuningStartsFromTheCheckpointsWeightsWithAFreshSchedule) {
  const auto pretrained = run_dir("pretrained");
  std::string yaml;
  run(tiny_config(pretrained, "mono", {}, &yaml), yaml);
  const auto init = (pretrained / "checkpoints/last.pt").string();
  const auto tuned = run_dir("tuned");
  const auto c =
      tiny_config(tuned, "maxpool",
                  {"model.init=" + init, "train.iterations=1", "train.lr=1e-12", "train.momentum=0",
                   "train.weight_decay=0", "train.checkpoint_every=1"},
                  &yaml);
  const auto r = run(c, yaml);
  EXPECT_EQ(r.iteration, 1);
  auto [a, ia] = model::load_model_checkpoint(init);
  auto [b, ib] = model::load_model_checkpoint((tuned / "checkpoints/last.pt").string());
  EXPECT_EQ(ib.variant, "maxpool");
  const auto pb = b->named_parameters();
  for (const auto& p : a->named_parameters())
    EXPECT_TRUE(torch::allclose(pb[p.key()], p.value(), 0, 1e-9)) << p.key();
  // A scratch run from the same seed starts elsewhere: the comparison above can fail.
  const auto scratch = run_dir("scratch");
  run(tiny_config(scratch, "maxpool",
                  {"train.iterations=1", "train.lr=1e-12", "train.checkpoint_every=1"}, &yaml),
      yaml);
  auto [s, is] = model::load_model_checkpoint((scratch / "checkpoints/last.pt").string());
  EXPECT_FALSE(
      torch::allclose(s->named_parameters()[0].value(), a->named_parameters()[0].value(), 0, 1e-3));

  const auto wide = run_dir("wide");
  try {
    run(tiny_config(wide, "maxpool", {"model.init=" + init, "model.width=0.125"}, &yaml), yaml);
    FAIL() << "a wider network took the weights";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("key 'model.init'"), std::string::npos) << m;
    EXPECT_NE(m.find(init + ": tensor 'rgb1."), std::string::npos) << m;
    EXPECT_NE(m.find("[4, 3, 3, 3] in the file, [8, 3, 3, 3] in the network being trained"),
              std::string::npos)
        << m;
  }
}

// The metrics lines of a run, as parsed JSON objects.
std::vector<YAML::Node> metrics_of(const fs::path& out) {
  std::ifstream in(out / "metrics.jsonl");
  std::vector<YAML::Node> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(YAML::Load(l));
  return lines;
}

// Issue 14: resumed at an iteration that is not a multiple of log_every, the next line
// averaged only the steps after the resume. The open window is checkpointed now: every
// line equals the uninterrupted run's (timings aside).
TEST(Trainer, AResumedRunLogsTheSameWindowsAsAnUninterruptedOne) {
  const auto straight = run_dir("window_straight"), stopped = run_dir("window_stopped");
  std::string y1, y2;
  run(tiny_config(straight, "mono", {}, &y1), y1);
  const auto c2 = tiny_config(stopped, "mono", {}, &y2);
  run(c2, y2, false, /*stop_after=*/3);  // log_every 2: iteration 3 is inside a window
  run(c2, y2, /*resume=*/true);
  const auto a = metrics_of(straight), b = metrics_of(stopped);
  ASSERT_EQ(a.size(), b.size());
  int windows = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i]["iteration"].as<int>(), b[i]["iteration"].as<int>());
    for (const char* key : {"loss", "pixel_accuracy", "val_mean_iou"})
      if (a[i][key]) {
        EXPECT_EQ(a[i][key].as<double>(), b[i][key].as<double>()) << key << " line " << i;
        windows += std::string(key) == "loss";
      }
  }
  EXPECT_EQ(windows, 3);
}

// Issue 14: two trainings on one run.output both ran, one overwriting the other. The
// folder is locked for the run; the second is refused, naming the holder.
TEST(Trainer, ASecondWriterOfTheRunFolderIsRefusedNamingTheHolder) {
  const auto out = run_dir("locked");
  std::string yaml;
  const auto c = tiny_config(out, "mono", {}, &yaml);
  {
    io::FolderLock holder(out.string(), "test");
    try {
      run(c, yaml);
      FAIL() << "trained into a folder another writer holds";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("in use by another process (pid " +
                                           std::to_string(::getpid()) + ")"),
                std::string::npos)
          << e.what();
    }
    EXPECT_FALSE(fs::exists(out / "checkpoints"));
  }
  EXPECT_TRUE(run(c, yaml, false, 1).iteration == 1);  // released: the folder is free
}

// Issue 14: temporary files of a run killed while writing a checkpoint stayed for ever;
// a damaged best.pt was found only when the run ended. Both are dealt with at the start.
TEST(Trainer, ResumeRemovesStaleTemporariesAndRefusesADamagedBestCheckpoint) {
  const auto out = run_dir("stale");
  std::string yaml;
  const auto c = tiny_config(out, "mono", {}, &yaml);
  run(c, yaml, false, /*stop_after=*/3);  // validated at 3: best.pt exists
  ASSERT_TRUE(fs::exists(out / "checkpoints/best.pt"));
  for (const char* f :
       {"checkpoints/last.pt.tmp.4242", "metrics.jsonl.tmp.17", "curves.png.tmp.9.png"})
    std::ofstream(out / f) << "half";
  std::ofstream(out / "notes.tmp.txt") << "mine";  // not ours: kept
  const auto best = out / "checkpoints/best.pt";
  const auto size = fs::file_size(best);
  fs::resize_file(best, size / 2);  // damaged
  try {
    run(c, yaml, /*resume=*/true);
    FAIL() << "resumed with a damaged best.pt";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(best.string() + ": cannot be read"), std::string::npos)
        << e.what();
  }
  for (const char* f :
       {"checkpoints/last.pt.tmp.4242", "metrics.jsonl.tmp.17", "curves.png.tmp.9.png"})
    EXPECT_FALSE(fs::exists(out / f)) << f;
  EXPECT_TRUE(fs::exists(out / "notes.tmp.txt"));
  EXPECT_EQ(train::checkpoint_iteration((out / "checkpoints/last.pt").string()), 3);
  fs::remove(best);  // the user's way out: validation chooses a new best
  EXPECT_TRUE(run(c, yaml, /*resume=*/true).finished);
}

TEST(Trainer, ANonFiniteScaleLossIsNamed) {
  try {
    train::check_finite_losses(7, {1.0, std::nan(""), 2.0, 1.0, 1.0}, "runs/x/checkpoints/last.pt");
    FAIL() << "accepted NaN";
  } catch (const train::TrainingDiverged& e) {
    EXPECT_NE(std::string(e.what()).find("at iteration 7: the loss at scale 1 (1/8 resolution) is "
                                         "nan; the last good checkpoint is runs/x/"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(train::check_finite_losses(7, {1, 2, 3, 4, 5}, ""));
  EXPECT_THROW(train::check_finite_losses(7, {1, 2, 3, 4, INFINITY}, ""), train::TrainingDiverged);
}

// A diverging run (absurd learning rate) stops with the iteration named, whether the loss
// or the updated weights turn non-finite first, and its last checkpoint is finite.
TEST(Trainer, DivergenceStopsTrainingAndKeepsTheLastGoodCheckpoint) {
  const auto out = run_dir("diverge");
  std::string yaml;
  const auto c = tiny_config(
      out, "mono",
      {"train.lr=1e5", "train.iterations=50", "train.checkpoint_every=1", "model.dropout=0"},
      &yaml);
  try {
    run(c, yaml);
    FAIL() << "did not diverge";
  } catch (const train::TrainingDiverged& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("training diverged at iteration "), std::string::npos) << m;
    EXPECT_NE(m.find("last.pt"), std::string::npos) << m;
  }
  // The last checkpoint holds finite weights.
  auto [net, info] = model::load_model_checkpoint((out / "checkpoints/last.pt").string());
  for (const auto& p : net->parameters()) EXPECT_TRUE(torch::isfinite(p).all().item<bool>());
}

}  // namespace
}  // namespace mvcnet::test
