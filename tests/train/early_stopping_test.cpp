// The stopping rule (train/early_stopping.h) on hand-made score sequences, and in
// mvcnet-train on the tiny world: stops on a plateau, keeps (exports) the best, honours
// the cap, and resumes exactly in the middle of its patience.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>

#include "mvcnet/model/predictor.h"
#include "mvcnet/train/early_stopping.h"
#include "mvcnet/train/trainer.h"
#include "mvcnet/train/training_checkpoint.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;
using train::StoppingRule;
using train::StoppingState;

TEST(StoppingRule, AnImprovementMustExceedTheMinimumDeltaAndTheBestIsKeptAnyway) {
  const StoppingRule rule{/*patience=*/2, /*min_delta=*/0.01};
  StoppingState s;
  // (iteration, score, new best?, validations since the last improvement, stop?), by
  // hand: 0.30 is the first (best, the reference); 0.305 is a new best but not 0.01
  // above 0.30; 0.32 > 0.31 improves (reference 0.32); 0.31 is neither; 0.329 is the new
  // best but not above 0.33: two validations without an improvement, patience 2 spent.
  struct Step {
    int64_t it;
    double score;
    bool best;
    int64_t stale;
    bool stop;
  };
  for (const auto& e : std::vector<Step>{{100, 0.30, true, 0, false},
                                         {200, 0.305, true, 1, false},
                                         {300, 0.32, true, 0, false},
                                         {400, 0.31, false, 1, false},
                                         {500, 0.329, true, 2, true}}) {
    SCOPED_TRACE(e.it);
    EXPECT_EQ(train::observe(rule, s, e.it, e.score), e.best);
    EXPECT_EQ(s.stale, e.stale);
    EXPECT_EQ(train::exhausted(rule, s), e.stop);
  }
  EXPECT_DOUBLE_EQ(s.best, 0.329);  // the highest score is the one kept
  EXPECT_EQ(s.best_iteration, 500);
  EXPECT_DOUBLE_EQ(s.reference, 0.32);
  // A first score of 0 counts even with the largest delta; patience 0 never stops.
  StoppingState z;
  EXPECT_TRUE(train::observe({0, 1.0}, z, 10, 0.0));
  for (int i = 0; i < 50; ++i) train::observe({0, 1.0}, z, 20 + i, 0.5);
  EXPECT_EQ(z.stale, 50);
  EXPECT_FALSE(train::exhausted({0, 1.0}, z));
  // With delta 0 any gain counts, a tie does not (the trainer's rule before this one).
  StoppingState t;
  train::observe({3, 0}, t, 1, 0.4);
  EXPECT_FALSE(train::observe({3, 0}, t, 2, 0.4));
  EXPECT_EQ(t.stale, 1);
  EXPECT_TRUE(train::observe({3, 0}, t, 3, 0.4000001));
  EXPECT_EQ(t.stale, 0);
}

TEST(StoppingRule, ReasonsRoundTripAndAnUnknownOneIsNamed) {
  for (auto r : {train::StopReason::kRunning, train::StopReason::kFixed,
                 train::StopReason::kPlateau, train::StopReason::kCap})
    EXPECT_EQ(train::stop_reason_from_string(train::to_string(r)), r);
  try {
    train::stop_reason_from_string("tired");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'tired'"), std::string::npos);
  }
}

fs::path stopping_run_dir(const std::string& name) {
  return fresh_run_dir("mvcnet_early_stopping_test", name);
}

// A minimum delta of 50 points: only the first validation (iteration 3) can improve, so
// with patience 2 the validations at 6 and 9 spend it and the run stops at 9 of its 30.
// The best of the three is still the one kept.
const std::vector<std::string> kPlateau = {
    "train.iterations=30", "train.val_every=3", "train.checkpoint_every=3",
    "train.early_stop_patience=2", "train.early_stop_min_delta=0.5"};

TEST(TrainToConvergence, StopsOnAPlateauAndExportsTheBestCheckpoint) {
  for (const std::string variant : {"mono", "maxpool"}) {
    SCOPED_TRACE(variant);
    const auto out = stopping_run_dir("plateau_" + variant);
    std::string yaml;
    const auto r = run(tiny_config(out, variant, kPlateau, &yaml), yaml);
    EXPECT_TRUE(r.finished);
    EXPECT_EQ(r.iteration, 9);
    EXPECT_EQ(r.stop_reason, "plateau");
    // The best validation, read from metrics.jsonl (the first of the highest).
    int64_t best_at = 0;
    double best_score = -1;
    int validations = 0;
    std::ifstream metrics(out / "metrics.jsonl");
    for (std::string line; std::getline(metrics, line);) {
      const auto m = YAML::Load(line);
      if (!m["val_mean_iou"]) continue;
      ++validations;
      if (m["val_mean_iou"].as<double>() > best_score)
        best_score = m["val_mean_iou"].as<double>(), best_at = m["iteration"].as<int64_t>();
    }
    EXPECT_EQ(validations, 3);
    EXPECT_EQ(r.best_iteration, best_at);
    const auto summary = YAML::LoadFile((out / "summary.json").string());
    EXPECT_EQ(summary["iterations"].as<int>(), 9);
    EXPECT_EQ(summary["iterations_cap"].as<int>(), 30);
    EXPECT_EQ(summary["stop_reason"].as<std::string>(), "plateau");
    EXPECT_EQ(summary["best_iteration"].as<int64_t>(), best_at);
    EXPECT_NEAR(summary["best_val_mean_iou"].as<double>(), best_score, 1e-12);
    EXPECT_EQ(summary["exported_from"].as<std::string>(), "checkpoints/best.pt");
    // 2 labelled keyframes per step (data.sequences_per_batch), 9 steps.
    EXPECT_EQ(summary["labelled_keyframe_presentations"].as<int>(), 18);
    EXPECT_EQ(summary["images_seen"].as<int>(), variant == "mono" ? 18 : 36);
    EXPECT_EQ(train::checkpoint_iteration((out / "checkpoints/best.pt").string()), best_at);
    EXPECT_EQ(train::checkpoint_iteration((out / "checkpoints/last.pt").string()), 9);
    // The export is the best checkpoint's network, not the last one's.
    auto exported = model::Predictor::load((out / "model.pt").string());
    auto best = model::Predictor::load((out / "checkpoints/best.pt").string(), torch::kCPU,
                                       model::InferenceGraph::plain);
    auto last = model::Predictor::load((out / "checkpoints/last.pt").string(), torch::kCPU,
                                       model::InferenceGraph::plain);
    torch::manual_seed(1);
    const auto rgb = torch::rand({2, 3, 48, 64}), depth = torch::rand({2, 1, 48, 64}) * 3 + 0.5;
    EXPECT_TRUE(
        torch::allclose(exported->scores(rgb, depth), best->scores(rgb, depth), 1e-5, 1e-4));
    if (best_at != 9) {  // then the last weights are another network
      EXPECT_FALSE(
          torch::allclose(exported->scores(rgb, depth), last->scores(rgb, depth), 1e-5, 1e-4));
    }
  }
}

TEST(TrainToConvergence, TheCapEndsARunThatKeepsImprovingAndFixedRunsSayFixed) {
  std::string yaml;
  const auto capped = stopping_run_dir("cap");
  // Patience 100 is never spent in 6 iterations: the cap (train.iterations) ends the run.
  auto r = run(tiny_config(capped, "mono", {"train.early_stop_patience=100"}, &yaml), yaml);
  EXPECT_EQ(r.iteration, 6);
  EXPECT_EQ(r.stop_reason, "cap");
  EXPECT_EQ(YAML::LoadFile((capped / "summary.json").string())["stop_reason"].as<std::string>(),
            "cap");
  const auto fixed = stopping_run_dir("fixed");
  r = run(tiny_config(fixed, "mono", {}, &yaml), yaml);
  EXPECT_EQ(r.iteration, 6);
  EXPECT_EQ(r.stop_reason, "fixed");
  // A run that reached its cap goes on when resumed with a larger one.
  const auto more =
      tiny_config(capped, "mono", {"train.early_stop_patience=100", "train.iterations=8"}, &yaml);
  r = run(more, yaml, /*resume=*/true);
  EXPECT_EQ(r.iteration, 8);
}

TEST(TrainToConvergence, AStopInTheMiddleOfThePatienceResumesExactly) {
  const auto straight = stopping_run_dir("straight"), stopped = stopping_run_dir("stopped");
  std::string y1, y2;
  const auto a = run(tiny_config(straight, "maxpool", kPlateau, &y1), y1);
  const auto c2 = tiny_config(stopped, "maxpool", kPlateau, &y2);
  // Killed at 7: one validation since the best (6), one to go.
  const auto part = run(c2, y2, false, /*stop_after=*/7);
  EXPECT_FALSE(part.finished);
  EXPECT_EQ(part.iteration, 7);
  const auto b = run(c2, y2, /*resume=*/true);
  EXPECT_EQ(b.iteration, a.iteration);
  EXPECT_EQ(b.stop_reason, "plateau");
  EXPECT_EQ(b.best_iteration, a.best_iteration);
  expect_same_weights(straight / "checkpoints/last.pt", stopped / "checkpoints/last.pt");
  expect_same_weights(straight / "checkpoints/best.pt", stopped / "checkpoints/best.pt");
  // Resumed after the stop (killed before its export), nothing more is trained.
  fs::remove(stopped / "model.pt");
  fs::remove(stopped / "summary.json");
  const auto again = run(c2, y2, /*resume=*/true);
  EXPECT_TRUE(again.finished);
  EXPECT_EQ(again.iteration, 9);
  EXPECT_TRUE(fs::exists(stopped / "model.pt"));
  expect_same_weights(straight / "checkpoints/last.pt", stopped / "checkpoints/last.pt");
}

TEST(TrainToConvergence, FrozenBatchNormKeepsTheStartingStatisticsAndLearnsTheRest) {
  const auto init = (stopping_run_dir("bn_init") / "init.pt");
  fs::create_directories(init.parent_path());
  write_tiny_model(init.string());
  auto [start, info] = model::load_model_checkpoint(init.string());
  for (const std::string mode : {"frozen", "batch"}) {
    SCOPED_TRACE(mode);
    const auto out = stopping_run_dir("bn_" + mode);
    std::string yaml;
    run(tiny_config(
            out, "maxpool",
            {"model.init=" + init.string(), "model.batch_norm=" + mode, "train.iterations=3"},
            &yaml),
        yaml);
    auto [tuned, ti] = model::load_model_checkpoint((out / "checkpoints/last.pt").string());
    const auto before = start->named_buffers();
    int same = 0, stats = 0;
    for (const auto& b : tuned->named_buffers()) {
      if (b.key().find("running_") == std::string::npos) continue;
      ++stats;
      same += torch::equal(b.value(), before[b.key()]);
    }
    EXPECT_GT(stats, 0);
    // Frozen: every running statistic as it came; batch: every one moved.
    EXPECT_EQ(same, mode == "frozen" ? stats : 0);
    // The weights learn in both.
    const auto p0 = start->named_parameters();
    int moved = 0;
    for (const auto& p : tuned->named_parameters()) moved += !torch::equal(p.value(), p0[p.key()]);
    EXPECT_GT(moved, 0);
  }
}

}  // namespace
}  // namespace mvcnet::test
