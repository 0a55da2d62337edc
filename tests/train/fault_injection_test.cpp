// Fault injection (issue 14): the tools killed with SIGKILL at random points leave
// outputs that are complete or absent, never half-written, and a rerun finishes the
// job (training exactly, to the uninterrupted run's weights); a full disk (a file-size
// limit) and a read-only output folder give errors naming the file and leave earlier
// results intact.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/imgcodecs.hpp>

#include <functional>
#include <random>
#include <regex>
#include <sstream>

#include "../common/test_failures.h"
#include "dist_fixture.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/predictor.h"
#include "mvcnet/train/training_checkpoint.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

fs::path fault_fresh(const std::string& name) {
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

// Every output file (temporaries aside, which the next run removes, and the folder's
// .lock, which a kill between its creation and its pid's write leaves empty) is whole: not
// empty; images decode; JSON parses into an object; every line of a .jsonl does, and the
// file ends with its line's newline; text trajectories have 8 numbers per line; YAML
// configs parse into a map; sequence files, checkpoints and the export read back; the
// output folder's marker names its tool. A file of any other kind is reported, so that a
// new output cannot pass unchecked. Logs (*.log) are the runs' own and not checked.
void expect_complete_outputs(const fs::path& out) {
  if (!fs::exists(out)) return;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (!e.is_regular_file() || is_temporary(e.path())) continue;
    const auto p = e.path();
    const auto ext = p.extension().string();
    const auto name = p.filename().string();
    if (name == ".lock" || ext == ".log") continue;
    SCOPED_TRACE(p.string());
    const std::string text = text_of(p);
    if (text.empty()) {
      ADD_FAILURE() << p << " is empty";
      continue;
    }
    if (ext == ".png") {
      EXPECT_FALSE(cv::imread(p.string(), cv::IMREAD_UNCHANGED).empty()) << p << " does not decode";
    } else if (ext == ".json") {
      YAML::Node n;
      EXPECT_NO_THROW(n = YAML::Load(text)) << p;
      EXPECT_TRUE(n.IsMap()) << p << " is not a JSON object";
    } else if (ext == ".jsonl") {
      EXPECT_EQ(text.back(), '\n') << p << " ends inside a line";
      std::istringstream lines(text);
      int n = 0;
      for (std::string line; std::getline(lines, line); ++n) {
        YAML::Node record;
        EXPECT_NO_THROW(record = YAML::Load(line)) << p << " line " << n + 1;
        EXPECT_TRUE(record.IsMap()) << p << " line " << n + 1 << " is not a JSON object";
      }
    } else if (ext == ".txt") {
      EXPECT_EQ(text.back(), '\n') << p << " ends inside a line";
      std::istringstream lines(text);
      for (std::string line; std::getline(lines, line);) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream f(line);
        double v;
        int fields = 0;
        while (f >> v) ++fields;
        EXPECT_TRUE(fields == 8 && f.eof()) << p << ": '" << line << "'";
      }
    } else if (name == "config.resolved.yaml") {
      YAML::Node n;
      EXPECT_NO_THROW(n = YAML::Load(text)) << p;
      EXPECT_TRUE(n.IsMap()) << p;
    } else if (ext == ".yaml" && p.parent_path().filename() == "sequences") {
      EXPECT_NO_THROW(io::read_sequence(p.string(), false)) << p;
    } else if (ext == ".pt") {  // checkpoints and the TorchScript export
      EXPECT_NO_THROW(model::Predictor::load(p.string())) << p;
    } else if (name == ".mvcnet-output") {
      EXPECT_TRUE(text.rfind("mvcnet-", 0) == 0 && text.back() == '\n') << p << ": " << text;
    } else {
      ADD_FAILURE() << p << ": no check for this kind of output";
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

int run_train(const std::vector<std::string>& run, const fs::path& log,
              std::vector<std::string> extra = {}) {
  std::vector<std::string> args = run;
  args.insert(args.end(), extra.begin(), extra.end());
  auto c = spawn("mvcnet-train", args, {}, log);
  return wait_for(c, 300);
}

// The check of whole files can fail: an empty JSON file, a cut PNG, a .jsonl cut inside
// its last line, a trajectory cut inside a line and a file of an unknown kind are each
// reported; a folder of whole files is not.
TEST(FaultInjection, TheWholeFileCheckFindsEmptyAndCutFiles) {
  const auto dir = fault_fresh("whole_file_check");
  fs::create_directories(dir / "sequences");
  const auto model = (dir / "model.pt").string();
  write_tiny_model(model);
  cv::imwrite((dir / "a.png").string(), cv::Mat(4, 4, CV_8U, cv::Scalar(3)));
  std::ofstream(dir / "summary.json") << "{\"keyframes\": 2}\n";
  std::ofstream(dir / "metrics.jsonl") << "{\"iteration\": 1}\n{\"iteration\": 2}\n";
  std::ofstream(dir / "trajectory.txt") << "# t tx ty tz qx qy qz qw\n1 0 0 0 0 0 0 1\n";
  std::ofstream(dir / ".mvcnet-output") << "mvcnet-train\n";
  std::ofstream(dir / ".lock");  // empty, as a kill can leave it
  expect_complete_outputs(dir);
  const std::string png = text_of(dir / "a.png");
  const std::vector<std::pair<std::string, std::string>> broken = {
      {"summary.json", ""},
      {"a.png", png.substr(0, png.size() / 2)},
      {"metrics.jsonl", "{\"iteration\": 1}\n{\"itera"},
      {"trajectory.txt", "# t tx ty tz qx qy qz qw\n1 0 0 0 0 0"},
      {"model.pt", text_of(model).substr(0, 1000)},
      {"notes.bin", "x"}};
  for (const auto& [name, bytes] : broken) {
    const auto whole = fs::exists(dir / name) ? text_of(dir / name) : std::string();
    std::ofstream(dir / name, std::ios::binary) << bytes;
    EXPECT_FALSE(failures_of([&] { expect_complete_outputs(dir); }).empty()) << name << " passed";
    if (whole.empty())
      fs::remove(dir / name);
    else
      std::ofstream(dir / name, std::ios::binary) << whole;
  }
  EXPECT_TRUE(failures_of([&] { expect_complete_outputs(dir); }).empty());
}

TEST(FaultInjection, TrainingKilledAtRandomPointsResumesToTheUninterruptedWeights) {
  const auto whole = fault_fresh("train_whole"), killed = fault_fresh("train_killed");
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(run_train(run_args(whole, 160), whole.string() + ".log"), 0);
  // Kills spread over the run's length (start-up, steps, checkpoint writes).
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto config = run_args(killed, 160);
  const auto last = killed / "checkpoints/last.pt";
  constexpr int kKills = 6;
  int resumed = 0, after_a_checkpoint = 0;
  for (int k = 0; k < kKills && !fs::exists(killed / "model.pt"); ++k) {
    const bool resume = fs::exists(last);
    const int64_t from = resume ? train::checkpoint_iteration(last.string()) : 0;
    resumed += resume;
    std::vector<std::string> args = config;
    if (resume) args.push_back("--resume");
    auto c =
        spawn("mvcnet-train", args, {}, killed.string() + ".kill" + std::to_string(k) + ".log");
    double at = std::min(random_delay(1.0, 2.2), 0.8 * seconds);
    if (k == kKills - 1 && after_a_checkpoint == 0) {
      // None has yet (a slow machine's start-up): this one waits for the run's next
      // checkpoint and kills it soon after, mid-step or mid-write.
      const auto t = std::chrono::steady_clock::now();
      while (std::chrono::steady_clock::now() - t < std::chrono::seconds(120) &&
             !(fs::exists(last) && train::checkpoint_iteration(last.string()) > from))
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      at = random_delay(0.0, 0.2);
    }
    kill_after(c, at);
    const bool finished = fs::exists(killed / "model.pt");
    const int64_t reached = fs::exists(last) ? train::checkpoint_iteration(last.string()) : 0;
    // The kill came after this run had written a checkpoint of its own and before its end.
    after_a_checkpoint += !finished && reached > from;
    std::printf(
        "kill %d after %.2f s: started at iteration %lld, last.pt %s%s\n", k, at,
        static_cast<long long>(from),
        fs::exists(last) ? ("at iteration " + std::to_string(reached)).c_str() : "not written yet",
        finished ? " (the run had finished)" : "");
    SCOPED_TRACE("after kill " + std::to_string(k));
    expect_complete_outputs(killed);
  }
  EXPECT_GE(after_a_checkpoint, 1) << "no kill landed after a checkpoint: resumption untested";
  EXPECT_GE(resumed, 1) << "no run resumed from a killed run's checkpoint";
  if (!fs::exists(killed / "model.pt")) {  // else a kill came after the end
    const bool resume = fs::exists(last);
    ASSERT_EQ(run_train(config, killed.string() + ".rest.log",
                        resume ? std::vector<std::string>{"--resume"} : std::vector<std::string>{}),
              0)
        << text_of(killed.string() + ".rest.log");
  }
  EXPECT_EQ(temporaries_in(killed), 0);
  expect_complete_outputs(killed);
  expect_same_weights(whole / "checkpoints/last.pt", killed / "checkpoints/last.pt");
}

TEST(FaultInjection, FusionAndTrackingKilledLeaveOnlyWholeFilesAndARerunFinishes) {
  const auto dir = fault_fresh("fuse_track");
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
  const auto out = fault_fresh("full_disk");
  const auto config = run_args(out, 6);
  ASSERT_EQ(run_train(config, out.string() + ".first.log", {"--stop-after", "2"}), 0);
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
  EXPECT_EQ(run_train(config, out.string() + ".rest.log", {"--resume"}), 0);
}

// Root writes anywhere: as root the tool runs without the two capabilities that override
// file permissions (setpriv --bounding-set=-dac_override,-dac_read_search), so the folder's
// mode applies to it as to any user. It keeps root's uid, so it still reaches the build
// wherever root's checkout lies (a private mktemp -d folder included), which running it as
// another user ('nobody') cannot: that user may not enter the checkout's parents, and the
// tool then fails to load its libraries (exit 127) before it gets to the folder. Where
// even that cannot run the tool (no setpriv, capabilities that cannot be dropped, a checkout
// root reaches only by overriding its permissions), the test says so and is skipped.
TEST(FaultInjection, AReadOnlyOutputFolderGivesAnErrorNamingIt) {
  const auto dir = fault_fresh("read_only");
  fs::create_directories(dir / "ro");
  const auto model = (dir / "model.ckpt").string();
  write_tiny_model(model);
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec |
                                  fs::perms::group_read | fs::perms::group_exec |
                                  fs::perms::others_read | fs::perms::others_exec);
  const bool root = ::geteuid() == 0;
  const std::string as_user =
      root ? "exec setpriv --bounding-set=-dac_override,-dac_read_search " : "exec ";
  const std::string tool = std::string(MVCNET_BIN_DIR) + "/mvcnet-export";
  {
    auto probe = spawn("/bin/sh", {"-c", as_user + tool + " --help"}, {}, dir / "probe.log");
    const int code = wait_for(probe, 60);
    if (code != 0)
      GTEST_SKIP() << "cannot run " << tool
                   << (root ? " as root without CAP_DAC_OVERRIDE (setpriv)" : "") << " (exit "
                   << code
                   << "), so no folder can be made read-only for it here: " << text_of(probe.log);
  }
  // The tool can write where it may: the case below fails for the folder's mode alone.
  const auto writable = (dir / "export").string();
  {
    auto c =
        spawn("/bin/sh", {"-c", as_user + tool + " --checkpoint " + model + " --out " + writable},
              {}, dir / "writable.log");
    ASSERT_EQ(wait_for(c, 120), 0) << text_of(c.log);
    ASSERT_TRUE(fs::is_regular_file(dir / "export" / "model.pt"));
  }
  const auto target = (dir / "ro").string();
  auto c = spawn("/bin/sh", {"-c", as_user + tool + " --checkpoint " + model + " --out " + target},
                 {}, dir / "export.log");
  EXPECT_EQ(wait_for(c, 120), 1);
  const std::string log = text_of(c.log);
  EXPECT_NE(log.find(target), std::string::npos) << log;
  EXPECT_TRUE(fs::is_empty(dir / "ro"));
  EXPECT_NO_THROW(model::load_model_checkpoint(model));
}

}  // namespace
}  // namespace mvcnet::test
