// mvcnet-train and mvcnet-fuse as several processes on localhost: 2 ranks x 3 images
// against 1 process x 6, exact resumption after a rank is killed, a dead rank ending
// the run, and sharded fusion writing one process's bytes.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "../common/synthetic_world.h"
#include "../common/test_failures.h"
#include "dist_fixture.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/model_info.h"
#include "mvcnet/train/training_checkpoint.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// 12 sequences of 64x48 frames, every one a training sequence (no split).
const fs::path& dist_world() {
  auto o = world_options(2, 36, 64, 48, /*seed=*/9);
  o.keyframe_every = 6;
  o.radius = 6;
  return synthetic_world("dist_test_world", o);
}

fs::path dist_fresh(const std::string& name) {
  const auto d =
      fs::temp_directory_path() / ("mvcnet_dist_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d;
}

// A config of `variant` with a global batch of 6 images: 6 keyframes (mono) or 2
// keyframes with 2 frames each (multi-view); dropout off, synchronised batch norm on, the
// paper's learning rate. (At 10x that rate this tiny network's training is chaotic:
// float64 rounding differences grow about 10x per step.)
fs::path config_file(const fs::path& out, const std::string& variant, int iterations,
                     int checkpoint_every = 5, double timeout_s = 60,
                     const std::string& dtype = "float32", int threads = 1) {
  const bool multi = variant != "mono";
  const fs::path file = out.string() + ".yaml";
  std::ofstream(file) << "base: " << MVCNET_SOURCE_DIR << "/configs/base.yaml\n"
                      << "run: {name: dist, output: " << out.string() << "}\n"
                      << "model: {variant: " << variant << ", width: 0.0625, dropout: 0, "
                      << "sync_bn: true}\n"
                      << "data:\n  width: 64\n  height: 48\n  train: [" << dist_world().string()
                      << "]\n  val: [" << dist_world().string() << "]\n  val_limit: 5\n"
                      << "  sequences_per_batch: " << (multi ? 2 : 6) << "\n"
                      << "  frames_per_sequence: " << (multi ? 2 : 0) << "\n  workers: 1\n"
                      << "train: {iterations: " << iterations
                      << ", lr: 0.001, log_every: 5, val_every: 5, checkpoint_every: "
                      << checkpoint_every << ", threads: " << threads
                      << ", dist_timeout_s: " << timeout_s << ", dtype: " << dtype << "}\n";
  return file;
}

int train_processes(const fs::path& config, int nproc, const std::vector<std::string>& extra = {},
                    double timeout_s = 600) {
  std::vector<std::string> args{"--config", config.string(), "--no-progress"};
  if (nproc > 1) args.insert(args.end(), {"--nproc", std::to_string(nproc)});
  args.insert(args.end(), extra.begin(), extra.end());
  auto c = spawn("mvcnet-train", args, {}, config.string() + ".log");
  const int code = wait_for(c, timeout_s);
  if (code != 0) ADD_FAILURE() << text_of(c.log);
  return code;
}

// Largest relative difference ||a - b|| / ||b|| over the parameters and buffers that
// training moves. A convolution's bias followed by batch norm is not one of them (the
// norm's mean subtraction gives it zero gradient: its value is rounding noise, ~1e-16
// in float64); `noise` gets the largest absolute difference of those.
double largest_relative_difference(const fs::path& a, const fs::path& b, std::string* where,
                                   double* noise = nullptr) {
  auto [na, ia] = model::load_model_checkpoint(a.string());
  auto [nb, ib] = model::load_model_checkpoint(b.string());
  double worst = 0, worst_noise = 0;
  auto compare = [&](const std::string& key, const torch::Tensor& x, const torch::Tensor& y) {
    EXPECT_EQ(x.scalar_type(), y.scalar_type()) << key;
    const auto xd = x.to(torch::kDouble), yd = y.to(torch::kDouble);
    const double diff = (xd - yd).norm().item<double>();
    const bool before_norm = key.find(".conv") != std::string::npos && key.size() > 5 &&
                             key.compare(key.size() - 5, 5, ".bias") == 0;
    if (before_norm) {
      worst_noise = std::max(worst_noise, diff);
      return;
    }
    const double d = diff / std::max(yd.norm().item<double>(), 1e-30);
    if (d > worst) worst = d, *where = key;
  };
  const auto pb = nb->named_parameters();
  for (const auto& p : na->named_parameters()) compare(p.key(), p.value(), pb[p.key()]);
  const auto bb = nb->named_buffers();
  for (const auto& p : na->named_buffers()) compare(p.key(), p.value(), bb[p.key()]);
  if (noise) *noise = worst_noise;
  return worst;
}

// The validation records of a metrics.jsonl: iteration -> every val_* score and the
// best flag (1 or 0).
std::map<int64_t, std::map<std::string, double>> validations(const std::string& jsonl) {
  std::map<int64_t, std::map<std::string, double>> out;
  std::istringstream lines(jsonl);
  for (std::string line; std::getline(lines, line);) {
    const auto r = YAML::Load(line);
    if (!r["val_mean_iou"]) continue;
    auto& scores = out[r["iteration"].as<int64_t>()];
    for (const auto& kv : r) {
      const auto key = kv.first.as<std::string>();
      if (key.rfind("val_", 0) == 0) scores[key] = kv.second.as<double>();
      if (key == "best") scores[key] = kv.second.as<bool>() ? 1 : 0;
    }
  }
  return out;
}

// Every validation of run b scores what run a's does: the same iterations, the same
// scores (to `tol`), the same best flags.
void expect_same_validations(const std::string& a, const std::string& b, double tol) {
  const auto va = validations(a), vb = validations(b);
  EXPECT_FALSE(va.empty()) << "no validation in " << a;
  ASSERT_EQ(va.size(), vb.size());
  for (const auto& [it, scores] : va) {
    ASSERT_TRUE(vb.count(it)) << "no validation at iteration " << it;
    const auto& other = vb.at(it);
    EXPECT_EQ(scores.size(), other.size()) << "iteration " << it;
    EXPECT_GE(scores.size(), 4u) << "iteration " << it;  // pixel, class, mean IoU, best
    for (const auto& [key, value] : scores) {
      ASSERT_TRUE(other.count(key)) << key << " at iteration " << it;
      EXPECT_NEAR(other.at(key), value, tol) << key << " at iteration " << it;
    }
  }
}

class TwoRanksOfThree : public ::testing::TestWithParam<std::string> {};

// In float64, so that what is compared is the algorithm: float32 rounding (a sum over
// 3 + 3 images is not the sum over 6) is amplified by training, for the CPU kernels' own
// thread counts as much (measured by `bash scripts/bench.sh dist_float32`, not here).
TEST_P(TwoRanksOfThree, GiveTheWeightsOfOneProcessOfSix) {
  const std::string variant = GetParam();
  const auto one = dist_fresh(variant + "_one"), two = dist_fresh(variant + "_two");
  ASSERT_EQ(train_processes(config_file(one, variant, 10, 5, 60, "float64"), 1), 0);
  ASSERT_EQ(train_processes(config_file(two, variant, 10, 5, 60, "float64"), 2), 0);
  std::string where;
  double noise = 0;
  const double d = largest_relative_difference(one / "checkpoints/last.pt",
                                               two / "checkpoints/last.pt", &where, &noise);
  std::printf(
      "%s, 10 SGD steps in float64: largest relative weight difference %.3g (%s); "
      "conv biases before batch norm (rounding noise) differ by %.3g at most\n",
      variant.c_str(), d, where.c_str(), noise);
  EXPECT_LT(d, 1e-5) << where;
  EXPECT_LT(noise, 1e-12);
  // The run checked its replicas bit-identical at every checkpoint (else it fails), and
  // every rank logged into the run folder.
  EXPECT_TRUE(fs::exists(two / "logs/rank0.log"));
  EXPECT_TRUE(fs::exists(two / "logs/rank1.log"));
  EXPECT_TRUE(fs::exists(two / "model.pt"));
  // Validation sharded over the ranks scores what one process scores: every validation
  // record (iterations 5 and 10), every score. The weights agree to 1e-5 relative at
  // most, far below what flips a pixel's class, so the pixel counts and their ratios
  // agree to the records' printed digits.
  const auto metrics_one = text_of(one / "metrics.jsonl"),
             metrics_two = text_of(two / "metrics.jsonl");
  expect_same_validations(metrics_one, metrics_two, 1e-9);
  EXPECT_EQ(validations(metrics_one).size(), 2u);
  // The check can fail: one class's pixel flipped in one validation (1 / (5 x 64 x 48)
  // of the pixel accuracy) is found.
  std::string flipped = metrics_two;
  const auto at = flipped.find("\"val_pixel_accuracy\": ");
  ASSERT_NE(at, std::string::npos);
  const auto begin = at + std::string("\"val_pixel_accuracy\": ").size();
  const auto end = flipped.find_first_of(",}", begin);
  flipped.replace(begin, end - begin,
                  std::to_string(std::stod(flipped.substr(begin, end - begin)) + 1.0 / 15360));
  const auto failures = failures_of([&] { expect_same_validations(metrics_one, flipped, 1e-9); });
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_NE(failures[0].find("val_pixel_accuracy"), std::string::npos) << failures[0];
}

INSTANTIATE_TEST_SUITE_P(Variants, TwoRanksOfThree, ::testing::Values("mono", "maxpool"));

std::vector<pid_t> children_of(pid_t parent) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state;
    pid_t ppid;
    if (rest >> state >> ppid && ppid == parent) out.push_back(pid_t(std::stoi(name)));
  }
  return out;
}

bool wait_for_file(const fs::path& f, double seconds) {
  const auto end = Clock::now() + std::chrono::milliseconds(int64_t(seconds * 1000));
  while (Clock::now() < end) {
    if (fs::exists(f)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

TEST(DistributedTraining, ARunWhoseRankIsKilledResumesToTheUninterruptedRunsWeights) {
  const auto whole = dist_fresh("whole"), killed = dist_fresh("killed");
  ASSERT_EQ(train_processes(config_file(whole, "maxpool", 12, 2), 2), 0);

  const auto config = config_file(killed, "maxpool", 12, 2);
  auto launcher =
      spawn("mvcnet-train", {"--config", config.string(), "--no-progress", "--nproc", "2"}, {},
            killed.string() + ".first.log");
  ASSERT_TRUE(wait_for_file(killed / "checkpoints/last.pt", 120)) << text_of(launcher.log);
  std::vector<pid_t> ranks;
  for (int i = 0; i < 100 && ranks.size() < 2; ++i) ranks = children_of(launcher.pid);
  ASSERT_EQ(ranks.size(), 2u);
  std::sort(ranks.begin(), ranks.end());
  ::kill(ranks[1], SIGKILL);
  EXPECT_NE(wait_for(launcher, 120), 0);
  const std::string log = text_of(launcher.log);
  EXPECT_NE(log.find("was killed by signal 9"), std::string::npos) << log;
  ASSERT_FALSE(fs::exists(killed / "model.pt")) << "the run ended before the kill";

  ASSERT_EQ(train_processes(config, 2, {"--resume"}), 0);
  expect_same_weights(whole / "checkpoints/last.pt", killed / "checkpoints/last.pt");

  // Another number of processes cannot continue the run exactly: refused, naming both.
  auto three = spawn(
      "mvcnet-train",
      {"--config", config.string(), "--no-progress", "--resume", "--set", "train.iterations=14"},
      {}, killed.string() + ".one.log");
  EXPECT_NE(wait_for(three, 120), 0);
  const std::string refused = text_of(three.log);
  EXPECT_NE(refused.find("written by a run of 2 processes; this one has 1"), std::string::npos)
      << refused;
}

TEST(DistributedTraining, ARankKilledMidRunEndsTheOtherWithAMessageWithinTheTimeout) {
  const auto out = dist_fresh("dead_rank");
  const double timeout_s = 20;
  const auto config = config_file(out, "mono", 100000, 2, timeout_s);
  const std::string port = std::to_string(free_port());
  std::vector<Child> ranks;
  for (int r = 0; r < 2; ++r)
    ranks.push_back(spawn("mvcnet-train", {"--config", config.string(), "--no-progress"},
                          {{"RANK", std::to_string(r)},
                           {"WORLD_SIZE", "2"},
                           {"MASTER_ADDR", "127.0.0.1"},
                           {"MASTER_PORT", port}},
                          out.string() + ".rank" + std::to_string(r) + ".log"));
  ASSERT_TRUE(wait_for_file(out / "checkpoints/last.pt", 120)) << text_of(ranks[0].log);
  ::kill(ranks[1].pid, SIGKILL);
  wait_for(ranks[1], 10);
  const auto t0 = Clock::now();
  const int code = wait_for(ranks[0], timeout_s + 30);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  const std::string log = text_of(ranks[0].log);
  EXPECT_GT(code, 0) << log;  // not 0, and not killed by the test (-1)
  EXPECT_LT(s, timeout_s + 30);
  EXPECT_NE(log.find("rank 0:"), std::string::npos) << log;
  EXPECT_NE(log.find("[error]"), std::string::npos) << log;
  std::printf("rank 0 exited with %d, %.1f s after rank 1 was killed: %s\n", code, s,
              log.substr(log.rfind("[error]")).c_str());
}

TEST(DistributedTraining, UnderTorchrunARunEqualsTheLaunchersBitForBit) {
  if (std::system("/usr/bin/python3 -c 'import torch.distributed.run' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "no torchrun here (/usr/bin/python3 cannot import torch.distributed.run)";
  const auto ours = dist_fresh("ours"), theirs = dist_fresh("torchrun");
  ASSERT_EQ(train_processes(config_file(ours, "mono", 4), 2), 0);
  // Debian's torchrun (1.13) on Python 3.11 needs --redirects=1 --tee=1 (docs/distributed.md).
  auto c = spawn("/usr/bin/python3",
                 {"-m", "torch.distributed.run", "--redirects=1", "--tee=1", "--nproc_per_node",
                  "2", "--no_python", std::string(MVCNET_BIN_DIR) + "/mvcnet-train", "--config",
                  config_file(theirs, "mono", 4).string(), "--no-progress"},
                 {}, theirs.string() + ".log");
  ASSERT_EQ(wait_for(c, 300), 0) << text_of(c.log);
  std::string where;
  EXPECT_EQ(largest_relative_difference(ours / "checkpoints/last.pt",
                                        theirs / "checkpoints/last.pt", &where),
            0.0)
      << where;
}

// The largest relative difference over the batch norms' running statistics only.
double largest_running_statistics_difference(const fs::path& a, const fs::path& b,
                                             std::string* where) {
  auto [na, ia] = model::load_model_checkpoint(a.string());
  auto [nb, ib] = model::load_model_checkpoint(b.string());
  double worst = 0;
  const auto bb = nb->named_buffers();
  int compared = 0;
  for (const auto& p : na->named_buffers()) {
    if (p.key().find("running_") == std::string::npos) continue;
    const auto x = p.value().to(torch::kDouble), y = bb[p.key()].to(torch::kDouble);
    const double d = (x - y).norm().item<double>() / std::max(y.norm().item<double>(), 1e-30);
    if (d > worst) worst = d, *where = p.key();
    ++compared;
  }
  EXPECT_GT(compared, 10);
  return worst;
}

TEST(DistributedTraining, WithoutSynchronisedBatchNormRankZerosBuffersAreEveryRanks) {
  // Each rank's running statistics follow its own images; rank 0's are sent to the others
  // after every step, so the replica check at every checkpoint passes (it fails a run
  // whose replicas differ in any bit: ReplicaCheck.IdenticalReplicasPassAndADifferingBitIsNamed).
  const auto out = dist_fresh("nosync"), synced = dist_fresh("nosync_peer");
  const auto config = config_file(out, "mono", 4, 2);
  ASSERT_EQ(train_processes(config, 2, {"--set", "model.sync_bn=false"}), 0);
  const std::string log = text_of(out / "logs/rank0.log");
  EXPECT_NE(log.find("2 processes (gloo)"), std::string::npos) << log;
  EXPECT_EQ(log.find("synchronised batch norm"), std::string::npos) << log;
  // The replicas were compared at both checkpoints (iterations 2 and 4) and agreed.
  EXPECT_EQ(train::checkpoint_iteration((out / "checkpoints/last.pt").string()), 4);
  EXPECT_TRUE(fs::exists(out / "model.pt"));
  // The option took effect: the same run with synchronised batch norm (whose statistics
  // are those of all 6 images: TwoRanksOfThree) ends with other running statistics, its
  // buffers being no rank's own.
  ASSERT_EQ(train_processes(config_file(synced, "mono", 4, 2), 2), 0);
  EXPECT_NE(text_of(synced / "logs/rank0.log").find("synchronised batch norm"), std::string::npos);
  std::string where;
  const double d = largest_running_statistics_difference(out / "checkpoints/last.pt",
                                                         synced / "checkpoints/last.pt", &where);
  std::printf("running statistics without / with synchronised batch norm: %.3g relative (%s)\n", d,
              where.c_str());
  EXPECT_GT(d, 1e-3) << where;
}

TEST(DistributedTraining, RanksWithDifferentCommandLinesAreRefusedNamingThem) {
  const auto out = dist_fresh("mixed");
  const auto config = config_file(out, "mono", 4, 2, 30);
  const std::string port = std::to_string(free_port());
  std::vector<Child> ranks;
  for (int r = 0; r < 2; ++r) {
    std::vector<std::string> args{"--config", config.string(), "--no-progress"};
    if (r == 1) args.insert(args.end(), {"--stop-after", "3"});
    ranks.push_back(spawn("mvcnet-train", args,
                          {{"RANK", std::to_string(r)},
                           {"WORLD_SIZE", "2"},
                           {"MASTER_ADDR", "127.0.0.1"},
                           {"MASTER_PORT", port}},
                          out.string() + ".rank" + std::to_string(r) + ".log"));
  }
  for (auto& r : ranks) EXPECT_EQ(wait_for(r, 60), 1) << text_of(r.log);
  const std::string log = text_of(ranks[0].log);
  EXPECT_NE(log.find("rank 1 runs with ' --stop-after 3', rank 0 with ' --stop-after 0'"),
            std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(out / "checkpoints"));
}

TEST(DistributedTraining, ASignalToTheLauncherStopsEveryRank) {
  const auto out = dist_fresh("signalled");
  auto launcher = spawn(
      "mvcnet-train",
      {"--config", config_file(out, "mono", 100000, 2).string(), "--no-progress", "--nproc", "2"},
      {}, out.string() + ".log");
  ASSERT_TRUE(wait_for_file(out / "checkpoints/last.pt", 120)) << text_of(launcher.log);
  const auto ranks = children_of(launcher.pid);
  ASSERT_EQ(ranks.size(), 2u);
  ::kill(launcher.pid, SIGTERM);
  EXPECT_EQ(wait_for(launcher, 60), 128 + SIGTERM) << text_of(launcher.log);
  for (pid_t r : ranks) EXPECT_NE(::kill(r, 0), 0) << "rank process " << r << " still runs";
  EXPECT_NE(text_of(launcher.log).find("forwarding it to every rank"), std::string::npos);
}

TEST(ShardedFusion, TwoRanksWriteTheBytesOfOneProcess) {
  const auto dir = dist_fresh("fuse");
  fs::create_directories(dir);
  const auto ckpt = (dir / "model.pt").string();
  write_tiny_model(ckpt);
  auto fuse = [&](const std::string& name, int nproc) {
    std::vector<std::string> args{"--model",        ckpt,
                                  "--sequences",    dist_world().string(),
                                  "--out",          (dir / name).string(),
                                  "--views",        "6",
                                  "--threads",      "1",
                                  "--probabilities"};
    if (nproc > 1) args.insert(args.end(), {"--nproc", std::to_string(nproc)});
    auto c = spawn("mvcnet-fuse", args, {}, dir / (name + ".log"));
    const int code = wait_for(c, 300);
    EXPECT_EQ(code, 0) << text_of(c.log);
  };
  fuse("one", 1);
  fuse("two", 2);
  int files = 0;
  for (const char* sub :
       {"single", "fused", "color", "gt", "probabilities", "probabilities/single"})
    for (const auto& e : fs::directory_iterator(dir / "one" / sub)) {
      if (e.is_directory()) continue;
      const auto other = dir / "two" / sub / e.path().filename();
      ASSERT_TRUE(fs::exists(other)) << other;
      EXPECT_EQ(text_of(e.path()), text_of(other)) << other;
      ++files;
    }
  const auto keyframes = std::distance(fs::directory_iterator(dir / "one" / "fused"), {});
  EXPECT_GT(keyframes, 2);
  EXPECT_GE(files, 7 * keyframes);  // single, fused, 3 colour, gt, 2 probabilities for each
  const std::string summary = text_of(dir / "two" / "summary.json");
  EXPECT_NE(summary.find("\"processes\": 2"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"keyframes\": " + std::to_string(keyframes)), std::string::npos)
      << summary;
}

}  // namespace
}  // namespace mvcnet::test
