// Fault injection (issue 14): the tools killed with SIGKILL at random points leave
// outputs that are complete or absent, never half-written, and a rerun finishes the
// job (training exactly, to the uninterrupted run's weights); a full disk (a file-size
// limit) and a read-only output folder give errors naming the file and leave earlier
// results intact.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/imgcodecs.hpp>

#include <random>
#include <regex>

#include "dist_fixture.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/predictor.h"
#include "mvcnet/train/training_checkpoint.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

fs::path fresh(const std::string& name) {
  const auto d = fs::temp_directory_path() / "mvcnet_fault_test" / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d;
}

// The seeded random delay before each kill: early (start-up), mid-step, mid-write.
std::mt19937& random_stream() {
  static std::mt19937 rng(14);
  return rng;
}
double random_delay(double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(random_stream());
}

void kill_after(Child& c, double seconds) {
  std::this_thread::sleep_for(std::chrono::milliseconds(int64_t(seconds * 1000)));
  ::kill(c.pid, SIGKILL);
  wait_for(c, 60);
}

bool is_temporary(const fs::path& p) {
  static const std::regex temporary(R"(.+\.tmp\.[0-9]+(\.png)?)");
  return std::regex_match(p.filename().string(), temporary);
}

// Every output file (temporaries aside, which the next run removes) is whole: images
// decode, YAML/JSON parses, sequence files and checkpoints read back.
void expect_complete_outputs(const fs::path& out) {
  if (!fs::exists(out)) return;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (!e.is_regular_file() || is_temporary(e.path())) continue;
    const auto p = e.path();
    const auto ext = p.extension().string();
    SCOPED_TRACE(p.string());
    if (ext == ".png") {
      EXPECT_FALSE(cv::imread(p.string(), cv::IMREAD_UNCHANGED).empty());
    } else if (ext == ".json" || p.filename() == "config.resolved.yaml") {
      EXPECT_NO_THROW(YAML::LoadFile(p.string()));
    } else if (ext == ".yaml" && p.parent_path().filename() == "sequences") {
      EXPECT_NO_THROW(io::read_sequence(p.string(), false));
    } else if (ext == ".pt") {  // checkpoints and the TorchScript export
      EXPECT_NO_THROW(model::Predictor::load(p.string()));
    }
  }
}

int temporaries_in(const fs::path& out) {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(out)) n += is_temporary(e.path());
  return n;
}

// The tiny config file for `out` and the command line of a run on it.
std::vector<std::string> run_args(const fs::path& out, int iterations) {
  tiny_config(out, "mono", {});
  return {"--config",
          (out.parent_path() / (out.filename().string() + ".yaml")).string(),
          "--no-progress",
          "--set",
          "train.iterations=" + std::to_string(iterations),
          "--set",
          "train.checkpoint_every=2",
          "--set",
          "train.log_every=3",
          "--set",
          "train.val_every=4"};
}

int train(const std::vector<std::string>& run, const fs::path& log,
          std::vector<std::string> extra = {}) {
  std::vector<std::string> args = run;
  args.insert(args.end(), extra.begin(), extra.end());
  auto c = spawn("mvcnet-train", args, {}, log);
  return wait_for(c, 300);
}

TEST(FaultInjection, TrainingKilledAtRandomPointsResumesToTheUninterruptedWeights) {
  const auto whole = fresh("train_whole"), killed = fresh("train_killed");
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(train(run_args(whole, 160), whole.string() + ".log"), 0);
  // Kills spread over the run's length (start-up, steps, checkpoint writes).
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto config = run_args(killed, 160);
  constexpr int kKills = 6;
  for (int k = 0; k < kKills && !fs::exists(killed / "model.pt"); ++k) {
    const bool resume = fs::exists(killed / "checkpoints/last.pt");
    std::vector<std::string> args = config;
    if (resume) args.push_back("--resume");
    auto c =
        spawn("mvcnet-train", args, {}, killed.string() + ".kill" + std::to_string(k) + ".log");
    const double at = std::min(random_delay(1.0, 2.2), 0.8 * seconds);
    kill_after(c, at);
    const auto last = killed / "checkpoints/last.pt";
    std::printf(
        "kill %d after %.2f s: last.pt %s\n", k, at,
        fs::exists(last)
            ? ("at iteration " + std::to_string(train::checkpoint_iteration(last.string()))).c_str()
            : "not written yet");
    SCOPED_TRACE("after kill " + std::to_string(k));
    expect_complete_outputs(killed);
  }
  if (!fs::exists(killed / "model.pt")) {  // else a kill came after the end
    const bool resume = fs::exists(killed / "checkpoints/last.pt");
    ASSERT_EQ(train(config, killed.string() + ".rest.log",
                    resume ? std::vector<std::string>{"--resume"} : std::vector<std::string>{}),
              0)
        << text_of(killed.string() + ".rest.log");
  }
  EXPECT_EQ(temporaries_in(killed), 0);
  expect_same_weights(whole / "checkpoints/last.pt", killed / "checkpoints/last.pt");
}

TEST(FaultInjection, FusionAndTrackingKilledLeaveOnlyWholeFilesAndARerunFinishes) {
  const auto dir = fresh("fuse_track");
  fs::create_directories(dir);
  const auto model = (dir / "model.ckpt").string();
  write_tiny_model(model);
  struct Job {
    std::string tool;
    std::vector<std::string> args;
    fs::path out;
  };
  const std::vector<Job> jobs = {
      {"mvcnet-fuse",
       {"--model", model, "--sequences", tiny_world().string(), "--views", "6", "--threads", "1",
        "--out", (dir / "fused").string()},
       dir / "fused"},
      {"mvcnet-track",
       {"--tum", (tiny_world() / "scene_000").string(), "--keyframe-every", "4", "--threads", "1",
        "--out", (dir / "tracked").string()},
       dir / "tracked"}};
  for (const auto& job : jobs) {
    SCOPED_TRACE(job.tool);
    for (int k = 0; k < 3; ++k) {
      auto c = spawn(job.tool, job.args, {}, dir / (job.tool + std::to_string(k) + ".log"));
      kill_after(c, random_delay(0.3, 2.5));
      expect_complete_outputs(job.out);
    }
    auto c = spawn(job.tool, job.args, {}, dir / (job.tool + ".log"));
    ASSERT_EQ(wait_for(c, 300), 0) << text_of(c.log);
    expect_complete_outputs(job.out);
    EXPECT_EQ(temporaries_in(job.out), 0);
    EXPECT_TRUE(fs::exists(job.out / "summary.json"));
  }
  // The rerun replaced the killed runs' outputs: exactly one set, as summary.json says.
  const auto summary = YAML::LoadFile((dir / "fused/summary.json").string());
  int fused = 0;
  for (const auto& e : fs::directory_iterator(dir / "fused/fused")) fused += e.is_regular_file();
  EXPECT_EQ(fused, summary["keyframes"].as<int>());
}

// A file-size limit makes the checkpoint write fail as a full disk would (SIGXFSZ
// ignored, so the write returns an error): a clear error naming the file, exit 1, and
// the earlier checkpoint intact and resumable.
TEST(FaultInjection, AFullDiskStopsTrainingWithAnErrorAndKeepsTheLastCheckpoint) {
  const auto out = fresh("full_disk");
  const auto config = run_args(out, 6);
  ASSERT_EQ(train(config, out.string() + ".first.log", {"--stop-after", "2"}), 0);
  const auto last = (out / "checkpoints/last.pt").string();
  ASSERT_EQ(train::checkpoint_iteration(last), 2);
  std::string limited =
      "trap '' XFSZ; ulimit -f 256; exec " + std::string(MVCNET_BIN_DIR) + "/mvcnet-train --resume";
  for (const auto& a : config) limited += " " + a;
  auto c = spawn("/bin/sh", {"-c", limited}, {}, out.string() + ".full.log");
  EXPECT_EQ(wait_for(c, 300), 1);
  const std::string log = text_of(c.log);
  EXPECT_NE(log.find("cannot write"), std::string::npos) << log;
  EXPECT_NE(log.find("checkpoints/"), std::string::npos) << log;
  EXPECT_EQ(train::checkpoint_iteration(last), 2);
  EXPECT_EQ(temporaries_in(out), 0);
  EXPECT_EQ(train(config, out.string() + ".rest.log", {"--resume"}), 0);
}

// Root writes anywhere: the tool then runs as 'nobody', for whom the folder is read-only.
TEST(FaultInjection, AReadOnlyOutputFolderGivesAnErrorNamingIt) {
  const auto dir = fresh("read_only");
  fs::create_directories(dir / "ro");
  const auto model = (dir / "model.ckpt").string();
  write_tiny_model(model);
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec |
                                  fs::perms::group_read | fs::perms::group_exec |
                                  fs::perms::others_read | fs::perms::others_exec);
  fs::permissions(dir, fs::perms::all);
  const std::string as_user =
      ::geteuid() == 0 ? "exec setpriv --reuid=65534 --regid=65534 --clear-groups " : "exec ";
  const auto target = (dir / "ro/model.pt").string();
  auto c = spawn("/bin/sh",
                 {"-c", as_user + std::string(MVCNET_BIN_DIR) + "/mvcnet-export --checkpoint " +
                            model + " --out " + target},
                 {}, dir / "export.log");
  EXPECT_EQ(wait_for(c, 120), 1);
  const std::string log = text_of(c.log);
  EXPECT_NE(log.find(target), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(fs::is_empty(dir / "ro"));
  EXPECT_NO_THROW(model::load_model_checkpoint(model));
}

}  // namespace
}  // namespace mvcnet::test
