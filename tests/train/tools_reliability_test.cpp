// Issue 29, the third reliability pass, on the tools as a user runs them: a folder the
// ranks would refuse is refused before --nproc writes logs into it; a keyframe listed
// twice is refused, not fused twice; a RANK given twice is named; mvcnet-track leaves
// out a frame without depth and refuses a keyframe list with repeats; and a recording
// without labels goes through track, fuse and map.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "../common/shared_data.h"
#include "dist_fixture.h"
#include "mvcnet/config/yaml_file.h"
#include "mvcnet/io/sequence_file.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> lines_in(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Runs a tool of build/bin to the end (at most 120 s): its exit status, its log in `log`.
int run_tool(const std::string& tool, const std::vector<std::string>& args, const fs::path& dir,
             std::string* log) {
  Child c = spawn(tool, args, {}, dir / (tool + ".log"));
  const int code = wait_for(c, 120);
  *log = text_of(c.log);
  return code;
}

TEST(ToolsReliability, NprocRefusesAFolderTheRanksWouldRefuseBeforeWritingLogs) {
  const auto dir = fresh_run_dir("mvcnet_tools_reliability", "nproc");
  // Another run's folder: its last.pt, and no logs/ appear in it.
  const auto run_dir = dir / "other_run";
  fs::create_directories(run_dir / "checkpoints");
  std::ofstream(run_dir / "checkpoints" / "last.pt") << "another run";
  tiny_config(run_dir, "mono", {});
  std::string log;
  EXPECT_EQ(run_tool("mvcnet-train",
                     {"--config", (dir / "other_run.yaml").string(), "--nproc", "2"}, dir, &log),
            2)
      << log;
  EXPECT_NE(log.find("holds a run already"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(run_dir / "logs"));
  EXPECT_EQ(text_of(run_dir / "checkpoints" / "last.pt"), "another run");
  // mvcnet-fuse: a user's folder.
  const auto mine = dir / "mine";
  fs::create_directories(mine);
  std::ofstream(mine / "notes.txt") << "mine";
  std::ofstream(dir / "none.pt") << "not read: the folder is refused first";
  EXPECT_NE(run_tool("mvcnet-fuse",
                     {"--model", (dir / "none.pt").string(), "--sequences", tiny_world().string(),
                      "--out", mine.string(), "--nproc", "2"},
                     dir, &log),
            0);
  EXPECT_NE(log.find("was not written by mvcnet-fuse"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(mine / "logs"));
}

// A copy of scene `name` of the tiny world in `dir` (the sequence files' image paths are
// relative to their scene).
fs::path copy_scene(const fs::path& dir, const std::string& name) {
  const auto to = dir / name;
  fs::create_directories(dir);
  fs::copy(tiny_world() / name, to, fs::copy_options::recursive);
  return to;
}

TEST(ToolsReliability, AKeyframeInTwoSequenceFilesIsRefusedNotFusedTwice) {
  const auto dir = fresh_run_dir("mvcnet_tools_reliability", "copied");
  std::string scene;
  for (const auto& e : fs::directory_iterator(tiny_world()))
    if (e.is_directory() && fs::exists(e.path() / "sequences")) scene = e.path().filename();
  ASSERT_FALSE(scene.empty());
  const auto world = dir / "world";
  const auto copied = copy_scene(world, scene);
  fs::path first;
  for (const auto& e : fs::directory_iterator(copied / "sequences")) first = e.path();
  fs::copy_file(first, copied / "sequences" / "copy_of_a_keyframe.yaml");
  const auto model = dir / "model.ckpt";
  write_tiny_model(model.string());
  std::string log;
  EXPECT_NE(run_tool("mvcnet-fuse",
                     {"--model", model.string(), "--sequences", world.string(), "--out",
                      (dir / "fused").string(), "--views", "2"},
                     dir, &log),
            0);
  EXPECT_NE(log.find("copy_of_a_keyframe.yaml"), std::string::npos) << log;
  EXPECT_NE(log.find("each keyframe is fused once"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(dir / "fused" / "summary.json"));
  // Without the copy the same folder fuses, and the outputs are named by scene and
  // keyframe timestamp, not by the file's name.
  fs::remove(copied / "sequences" / "copy_of_a_keyframe.yaml");
  ASSERT_EQ(run_tool("mvcnet-fuse",
                     {"--model", model.string(), "--sequences", world.string(), "--out",
                      (dir / "fused").string(), "--views", "2"},
                     dir, &log),
            0)
      << log;
  const auto sequence = io::read_sequence(first.string());
  EXPECT_TRUE(
      fs::exists(dir / "fused" / "fused" /
                 (scene + "_" + io::format_timestamp(sequence.keyframe_timestamp) + ".png")));
}

TEST(ToolsReliability, ARankGivenTwiceIsRefusedNamingIt) {
  const auto server = serve_store();
  std::vector<std::string> errors(2);
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i)
    threads.emplace_back([&, i] {
      try {
        dist::Environment env;
        env.rank = 1;  // both: rank 0 never comes, so the one that is not refused times out
        env.world_size = 2;
        env.master_port = server->getPort();
        env.agent_store = true;
        dist::World::join(env, {"gloo", 3});
      } catch (const std::exception& e) {
        errors[size_t(i)] = e.what();
      }
    });
  for (auto& t : threads) t.join();
  const int refused =
      int(errors[0].find("RANK=1 is taken by another process") != std::string::npos) +
      int(errors[1].find("RANK=1 is taken by another process") != std::string::npos);
  EXPECT_EQ(refused, 1) << errors[0] << "\n" << errors[1];
}

// The shared TUM sample, copied so that a frame can be damaged.
fs::path tum_copy(const fs::path& dir) {
  const auto to = dir / "tum";
  fs::copy(shared_data() / "tum_fr1_desk_9", to, fs::copy_options::recursive);
  return to;
}

TEST(ToolsReliability, TrackLeavesOutAFrameWithoutDepthAndRefusesRepeatedKeyframes) {
  if (shared_data().empty())
    GTEST_SKIP() << "../shared/data is not beside this clone: real-data test skipped";
  const auto dir = fresh_run_dir("mvcnet_tools_reliability", "track");
  fs::create_directories(dir);
  const auto tum = tum_copy(dir);
  // Frame 4's depth is all zero: left out and counted, the run goes on.
  const auto depth_list = lines_in(tum / "depth.txt");
  std::vector<std::string> depth_files;
  for (const auto& line : depth_list)
    if (!line.empty() && line[0] != '#') depth_files.push_back(line.substr(line.find(' ') + 1));
  ASSERT_GE(depth_files.size(), 6u);
  cv::imwrite((tum / depth_files[4]).string(), cv::Mat(480, 640, CV_16U, cv::Scalar(0)));
  std::string log;
  ASSERT_EQ(run_tool("mvcnet-track",
                     {"--tum", tum.string(), "--keyframe-every", "4", "--radius", "2", "--out",
                      (dir / "tracked").string()},
                     dir, &log),
            0)
      << log;
  const auto summary = config::load_yaml_file(dir / "tracked" / "summary.json");
  EXPECT_GE(summary["odometry_failures"].as<int>() + summary["frames_failed"].as<int>(), 1) << log;
  // A timestamp given twice (or out of order) in --keyframes: refused, naming the lines.
  const auto rgb = lines_in(tum / "rgb.txt");
  std::vector<std::string> times;
  for (const auto& line : rgb)
    if (!line.empty() && line[0] != '#') times.push_back(line.substr(0, line.find(' ')));
  std::ofstream(dir / "keys.txt") << times[2] << "\n" << times[6] << "\n" << times[2] << "\n";
  EXPECT_NE(run_tool("mvcnet-track",
                     {"--tum", tum.string(), "--keyframes", (dir / "keys.txt").string(), "--out",
                      (dir / "tracked2").string()},
                     dir, &log),
            0);
  EXPECT_NE(log.find("keys.txt:3"), std::string::npos) << log;
  EXPECT_NE(log.find("comes before line 2"), std::string::npos) << log;
  std::ofstream(dir / "keys.txt") << times[2] << "\n" << times[2] << "\n";
  EXPECT_NE(run_tool("mvcnet-track",
                     {"--tum", tum.string(), "--keyframes", (dir / "keys.txt").string(), "--out",
                      (dir / "tracked2").string()},
                     dir, &log),
            0);
  EXPECT_NE(log.find("is the frame of line 1 again"), std::string::npos) << log;
  std::ofstream(dir / "keys.txt") << "# nothing\n";
  EXPECT_NE(run_tool("mvcnet-track",
                     {"--tum", tum.string(), "--keyframes", (dir / "keys.txt").string(), "--out",
                      (dir / "tracked3").string()},
                     dir, &log),
            0);
  EXPECT_NE(log.find("lists no keyframe"), std::string::npos) << log;
  // A recording without any depth: every pair fails; refused, not written as identity poses.
  for (const auto& f : depth_files)
    cv::imwrite((tum / f).string(), cv::Mat(480, 640, CV_16U, cv::Scalar(0)));
  EXPECT_NE(run_tool("mvcnet-track",
                     {"--tum", tum.string(), "--keyframe-every", "4", "--out",
                      (dir / "tracked4").string()},
                     dir, &log),
            0);
  EXPECT_NE(log.find("could be tracked"), std::string::npos) << log;
}

// Issue 29: mvcnet-fuse refused mvcnet-track's own output for a recording without labels
// ("the keyframe has no labels to train on"), so no user could map their own recording.
TEST(ToolsReliability, AnUnlabelledRecordingGoesThroughTrackFuseAndMap) {
  if (shared_data().empty())
    GTEST_SKIP() << "../shared/data is not beside this clone: real-data test skipped";
  const auto dir = fresh_run_dir("mvcnet_tools_reliability", "unlabelled");
  fs::create_directories(dir);
  std::string log;
  const auto tracked = dir / "tracked";
  ASSERT_EQ(run_tool("mvcnet-track",
                     {"--tum", (shared_data() / "tum_fr1_desk_9").string(), "--keyframe-every", "4",
                      "--radius", "2", "--out", tracked.string()},
                     dir, &log),
            0)
      << log;
  const auto model_ckpt = dir / "model.ckpt";
  write_tiny_model(model_ckpt.string());
  ASSERT_EQ(run_tool("mvcnet-export",
                     {"--checkpoint", model_ckpt.string(), "--out", (dir / "export").string()}, dir,
                     &log),
            0)
      << log;
  const auto fused = dir / "fused";
  ASSERT_EQ(run_tool("mvcnet-fuse",
                     {"--model", (dir / "export" / "model.pt").string(), "--sequences",
                      tracked.string(), "--out", fused.string(), "--views", "2", "--probabilities"},
                     dir, &log),
            0)
      << log;
  int keyframes = 0;
  for (const auto& e : fs::directory_iterator(tracked / "sequences")) {
    const auto s = io::read_sequence(e.path().string());
    EXPECT_TRUE(s.keyframe_labels.empty());
    const auto name = io::keyframe_name(e.path().string(), s);
    EXPECT_TRUE(fs::exists(fused / "fused" / (name + ".png"))) << name;
    EXPECT_TRUE(fs::exists(fused / "probabilities" / (name + ".npy"))) << name;
    EXPECT_FALSE(fs::exists(fused / "gt" / (name + ".png"))) << name;
    ++keyframes;
  }
  ASSERT_GE(keyframes, 2);
  const auto summary = config::load_yaml_file(fused / "summary.json");
  EXPECT_EQ(summary["keyframes"].as<int>(), keyframes);
  // Each tool's summary says where it came from (docs/tools.md, "Version and provenance").
  for (const auto& [file, tool] : std::vector<std::pair<fs::path, std::string>>{
           {tracked / "summary.json", "mvcnet-track"},
           {dir / "export" / "summary.json", "mvcnet-export"},
           {fused / "summary.json", "mvcnet-fuse"}}) {
    const auto p = config::load_yaml_file(file)["provenance"];
    ASSERT_TRUE(p) << file;
    EXPECT_NE(p["command_line"].as<std::string>().find(tool + " "), std::string::npos) << file;
    EXPECT_EQ(p["config_hash"].as<std::string>().size(), 16u) << file;
  }
  EXPECT_EQ(summary["labelled_keyframes"].as<int>(), 0);
  // The map, and its scores skipped with a note (no labels, no true mesh).
  ASSERT_EQ(run_tool("mvcnet-map",
                     {"--fused", fused.string(), "--sequences", tracked.string(), "--out",
                      (dir / "map").string(), "--evaluate"},
                     dir, &log),
            0)
      << log;
  EXPECT_TRUE(fs::exists(dir / "map" / "map.ply"));
  const auto map = config::load_yaml_file(dir / "map" / "summary.json");
  EXPECT_NE(map["provenance"]["command_line"].as<std::string>().find("mvcnet-map --fused"),
            std::string::npos);
  EXPECT_GT(map["mesh"]["vertices"].as<int64_t>(), 1000);
  EXPECT_EQ(map["evaluation"]["against_views"]["vertices_scored"].as<int64_t>(), 0);
  EXPECT_NE(map["evaluation"]["against_surface"].as<std::string>().find("not scored"),
            std::string::npos);
  // An unfinished fuse folder (summary.json is written last) is refused by the map as by
  // the evaluation; a rerun of the fuse into its folder refuses to remove the evaluation
  // inside it.
  fs::copy(fused, dir / "stopped", fs::copy_options::recursive);
  fs::remove(dir / "stopped" / "summary.json");
  EXPECT_NE(run_tool("mvcnet-map",
                     {"--fused", (dir / "stopped").string(), "--sequences", tracked.string(),
                      "--out", (dir / "map2").string()},
                     dir, &log),
            0);
  EXPECT_NE(log.find("an unfinished mvcnet-fuse output"), std::string::npos) << log;
  fs::create_directories(fused / "eval");  // mvcnet-eval's default report folder
  std::ofstream(fused / "eval" / ".mvcnet-output") << "mvcnet-eval\n";
  std::ofstream(fused / "eval" / "report.json") << "{}";
  EXPECT_NE(run_tool("mvcnet-fuse",
                     {"--model", (dir / "export" / "model.pt").string(), "--sequences",
                      tracked.string(), "--out", fused.string(), "--views", "2"},
                     dir, &log),
            0);
  EXPECT_NE(log.find("the output of mvcnet-eval"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(fused / "eval" / "report.json"));
}

// --compare writes its table, chart and numbers into the --out folder, by the
// output-folder rule: its own earlier folder is replaced (and the log says so), a user's
// folder and the reports' own folder are refused and left as they were.
TEST(ToolsReliability, CompareWritesItsThreeOutputsIntoTheOutFolder) {
  const auto dir = fresh_run_dir("mvcnet_tools_reliability", "compare");
  fs::create_directories(dir / "reports");
  const auto report = dir / "reports" / "a.json";
  std::ofstream(report) << "{\"method\": \"A\", \"classes\": [\"bed\"], \"sets\": {"
                           "\"single\": {\"pixel_accuracy\": 0.5, \"class_accuracy\": "
                           "0.5, \"mean_iou\": 0.25}}}\n";
  const auto out = dir / "table";
  std::string log;
  ASSERT_EQ(
      run_tool("mvcnet-eval", {"--compare", report.string(), "--out", out.string()}, dir, &log), 0)
      << log;
  for (const char* f : {"comparison.md", "comparison.png", "comparison.json"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  EXPECT_NE(text_of(out / "comparison.md").find("| A |"), std::string::npos)
      << text_of(out / "comparison.md");
  const auto numbers = config::load_yaml_file(out / "comparison.json");
  EXPECT_EQ(numbers["methods"][0]["method"].as<std::string>(), "A");
  EXPECT_NE(numbers["provenance"]["command_line"].as<std::string>().find("--compare"),
            std::string::npos);
  ASSERT_EQ(
      run_tool("mvcnet-eval", {"--compare", report.string(), "--out", out.string()}, dir, &log), 0)
      << log;
  EXPECT_NE(log.find("replacing the earlier outputs of mvcnet-eval --compare"), std::string::npos)
      << log;
  fs::create_directories(dir / "notes");
  std::ofstream(dir / "notes" / "mine.md") << "the user's";
  EXPECT_EQ(run_tool("mvcnet-eval",
                     {"--compare", report.string(), "--out", (dir / "notes").string()}, dir, &log),
            1);
  EXPECT_NE(log.find("was not written by mvcnet-eval --compare"), std::string::npos) << log;
  EXPECT_EQ(text_of(dir / "notes" / "mine.md"), "the user's");
  EXPECT_EQ(
      run_tool("mvcnet-eval", {"--compare", report.string(), "--out", (dir / "reports").string()},
               dir, &log),
      1);
  EXPECT_TRUE(fs::is_regular_file(report));
  // The old flags are gone: a usage error.
  EXPECT_EQ(
      run_tool("mvcnet-eval", {"--compare", report.string(), "--chart", (dir / "x.png").string()},
               dir, &log),
      2);
}

}  // namespace
}  // namespace mvcnet::test
