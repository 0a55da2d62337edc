// The tools' one interface (docs/tools.md, "Conventions"): each tool's --help lists the
// same flags as its section of docs/tools.md, shows every default, --version names the
// project version, commit and LibTorch, parse errors exit 2; outputs carry provenance;
// a TUM folder without camera.yaml gives a warning naming the assumed camera.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <regex>
#include <set>

#include "dist_fixture.h"
#include "mvcnet/config/yaml_file.h"
#include "train_fixture.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kTools{"mvcnet-synth", "mvcnet-prepare-nyu", "mvcnet-track",
                                      "mvcnet-train", "mvcnet-export",      "mvcnet-fuse",
                                      "mvcnet-eval",  "mvcnet-map"};

int run_cli(const std::string& tool, const std::vector<std::string>& args, const fs::path& dir,
            std::string* log) {
  Child c = spawn(tool, args, {}, dir / (tool + ".log"));
  const int code = wait_for(c, 120);
  *log = text_of(c.log);
  return code;
}

std::string join(const std::set<std::string>& s) {
  std::string out;
  for (const auto& x : s) out += " " + x;
  return out.empty() ? " (none)" : out;
}

// The flags of a tool's --help: "  -h,--help", "  --out TEXT REQUIRED", ...
std::set<std::string> help_flags(const std::string& help) {
  std::set<std::string> flags;
  static const std::regex line(R"(^\s+(?:-\w,)?(--[a-z0-9][a-z0-9-]*))");
  std::istringstream in(help);
  for (std::string l; std::getline(in, l);)
    if (std::smatch m; std::regex_search(l, m, line)) flags.insert(m[1]);
  return flags;
}

// The flags of the table rows in `tool`'s section of docs/tools.md ("## mvcnet-x" to the
// next "## "): the first cell's `--flag ...`.
std::set<std::string> documented_flags(const std::string& doc, const std::string& tool) {
  std::set<std::string> flags;
  std::istringstream in(doc);
  bool inside = false;
  static const std::regex row(R"(^\|\s*`(--[a-z0-9][a-z0-9-]*))");
  for (std::string l; std::getline(in, l);) {
    if (l.rfind("## ", 0) == 0) inside = l == "## " + tool;
    if (std::smatch m; inside && std::regex_search(l, m, row)) flags.insert(m[1]);
  }
  return flags;
}

TEST(ToolInterface, EveryToolsHelpMatchesDocsToolsMd) {
  const auto dir = fresh_run_dir("mvcnet_tool_interface", "help");
  fs::create_directories(dir);
  const std::string doc = text_of(fs::path(MVCNET_SOURCE_DIR) / "docs" / "tools.md");
  ASSERT_FALSE(doc.empty()) << "docs/tools.md is missing";
  for (const auto& tool : kTools) {
    std::string help;
    ASSERT_EQ(run_cli(tool, {"--help"}, dir, &help), 0) << tool << ": " << help;
    const auto shown = help_flags(help), documented = documented_flags(doc, tool);
    ASSERT_GT(documented.size(), 3u) << "docs/tools.md has no flag table under '## " << tool << "'";
    std::set<std::string> undocumented, gone;
    for (const auto& f : shown)
      if (!documented.count(f)) undocumented.insert(f);
    for (const auto& f : documented)
      if (!shown.count(f)) gone.insert(f);
    EXPECT_TRUE(undocumented.empty())
        << tool << ": in --help, not in docs/tools.md:" << join(undocumented);
    EXPECT_TRUE(gone.empty()) << tool << ": in docs/tools.md, not in --help:" << join(gone);
    for (const char* common : {"--help", "--version", "--threads", "--out"})
      EXPECT_TRUE(shown.count(common)) << tool << " has no " << common;
    // Every numeric option that is not required shows its default (CLI11: "UINT=50"); a
    // text option shows one unless it is empty.
    std::istringstream in(help);
    static const std::regex numeric(R"(^\s+--[a-z0-9-]+ (INT|UINT|FLOAT)\b)");
    for (std::string l; std::getline(in, l);) {
      if (std::regex_search(l, numeric) && l.find("REQUIRED") == std::string::npos) {
        EXPECT_NE(l.find('='), std::string::npos) << tool << ": no default shown: " << l;
      }
    }
    EXPECT_NE(help.find("Exit codes: 0 success, 1 the run failed, 2 usage or config error"),
              std::string::npos)
        << tool;
  }
}

// Every command of the README and docs/ that calls a tool uses only flags that tool has
// (a drifted synopsis is the commonest way a guide stops running as written). The
// commands are the fenced code blocks' lines, joined over trailing backslashes.
TEST(ToolInterface, EveryToolCommandInTheDocsUsesFlagsTheToolHas) {
  const auto dir = fresh_run_dir("mvcnet_tool_interface", "docs");
  fs::create_directories(dir);
  std::map<std::string, std::set<std::string>> flags;
  for (const auto& tool : kTools) {
    std::string help;
    ASSERT_EQ(run_cli(tool, {"--help"}, dir, &help), 0) << tool;
    flags[tool] = help_flags(help);
  }
  std::vector<fs::path> pages{fs::path(MVCNET_SOURCE_DIR) / "README.md"};
  for (const auto& e : fs::directory_iterator(fs::path(MVCNET_SOURCE_DIR) / "docs"))
    if (e.path().extension() == ".md") pages.push_back(e.path());
  static const std::regex call(R"((?:^|[\s/"])(mvcnet-[a-z]+(?:-[a-z]+)?)\b)");
  static const std::regex flag(R"((?:^|\s)(--[a-z][a-z0-9-]*))");
  int commands = 0;
  for (const auto& page : pages) {
    std::istringstream in(text_of(page));
    bool fenced = false;
    std::string command;
    int line_no = 0, start = 0;
    for (std::string l; std::getline(in, l);) {
      ++line_no;
      if (l.rfind("```", 0) == 0) {
        fenced = !fenced;
        continue;
      }
      if (!fenced) continue;
      if (command.empty()) start = line_no;
      command += l;
      if (!command.empty() && command.back() == '\\') {
        command.pop_back();
        command += " ";
        continue;
      }
      // One shell line may hold several commands (a pipe, &&): each tool's own flags are
      // those after its name up to the next tool or separator.
      std::string rest = command;
      command.clear();
      for (std::smatch m; std::regex_search(rest, m, call); rest = m.suffix()) {
        const std::string tool = m[1];
        if (!flags.count(tool)) continue;
        std::string args = m.suffix();
        for (const char* sep : {"|", "&&", ";", "mvcnet-"})
          if (const auto at = args.find(sep); at != std::string::npos) args = args.substr(0, at);
        ++commands;
        for (std::smatch f; std::regex_search(args, f, flag); args = f.suffix())
          EXPECT_TRUE(flags[tool].count(f[1]))
              << page.filename().string() << ":" << start << ": " << tool << " has no " << f[1];
      }
    }
  }
  EXPECT_GT(commands, 20) << "the docs' commands were not found";
}

TEST(ToolInterface, VersionAndParseErrorsAreTheSameInEveryTool) {
  const auto dir = fresh_run_dir("mvcnet_tool_interface", "version");
  fs::create_directories(dir);
  static const std::regex version(
      R"(^(mvcnet-[a-z-]+) (\d+\.\d+\.\d+) \(commit ([0-9a-f]{12}(\+dirty)?|unknown), LibTorch (\d+\.\d+\.\d+)\)\s*$)");
  for (const auto& tool : kTools) {
    std::string log;
    ASSERT_EQ(run_cli(tool, {"--version"}, dir, &log), 0) << tool << ": " << log;
    std::smatch m;
    ASSERT_TRUE(std::regex_match(log, m, version)) << tool << ": " << log;
    EXPECT_EQ(m[1], tool);
    // (CLI11 names a missing required option first, else the unknown one.)
    EXPECT_EQ(run_cli(tool, {"--no-such-flag"}, dir, &log), 2) << tool << ": " << log;
    EXPECT_NE(log.find("Run with --help for more information"), std::string::npos) << log;
    EXPECT_EQ(run_cli(tool, {"--threads", "-3"}, dir, &log), 2) << tool << ": " << log;
  }
  // A required option missing, a bad value and a config error are usage errors too.
  std::string log;
  EXPECT_EQ(run_cli("mvcnet-synth", {"--scenes", "2"}, dir, &log), 2) << log;
  EXPECT_NE(log.find("--out is required"), std::string::npos) << log;
  EXPECT_EQ(run_cli("mvcnet-synth", {"--out", (dir / "w").string(), "--no-such-flag"}, dir, &log),
            2)
      << log;
  EXPECT_NE(log.find("--no-such-flag"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(dir / "w"));
  EXPECT_EQ(run_cli("mvcnet-map",
                    {"--fused", dir.string(), "--sequences", dir.string(), "--out",
                     (dir / "map").string(), "--set", "map.no_such_key=1"},
                    dir, &log),
            2)
      << log;
  EXPECT_NE(log.find("no_such_key"), std::string::npos) << log;
}

TEST(ToolInterface, OutputsSayWhereTheyCameFrom) {
  const auto dir = fresh_run_dir("mvcnet_tool_interface", "provenance");
  fs::create_directories(dir);
  std::string log;
  const auto world = dir / "world";
  ASSERT_EQ(run_cli("mvcnet-synth",
                    {"--out", world.string(), "--scenes", "1", "--frames", "3", "--width", "160",
                     "--height", "120", "--seed", "7", "--test-fraction", "0", "--no-progress"},
                    dir, &log),
            0)
      << log;
  const auto p = config::load_yaml_file(world / "summary.json")["provenance"];
  ASSERT_TRUE(p) << text_of(world / "summary.json");
  EXPECT_TRUE(std::regex_match(p["version"].as<std::string>(), std::regex(R"(\d+\.\d+\.\d+)")));
  EXPECT_TRUE(std::regex_match(p["commit"].as<std::string>(),
                               std::regex(R"([0-9a-f]{12}(\+dirty)?|unknown)")));
  EXPECT_FALSE(p["libtorch"].as<std::string>().empty());
  const auto line = p["command_line"].as<std::string>();
  EXPECT_NE(line.find("mvcnet-synth --out " + world.string()), std::string::npos) << line;
  EXPECT_NE(line.find("--seed 7"), std::string::npos) << line;
  const auto hash = p["config_hash"].as<std::string>();
  EXPECT_TRUE(std::regex_match(hash, std::regex("[0-9a-f]{16}"))) << hash;
  // The same options give the same hash; another seed another one.
  const auto again = dir / "again", other = dir / "other";
  for (const auto& [out, seed] : {std::pair{again, "7"}, std::pair{other, "8"}})
    ASSERT_EQ(run_cli("mvcnet-synth",
                      {"--no-progress", "--out", out.string(), "--scenes", "1", "--frames", "3",
                       "--width", "160", "--height", "120", "--seed", seed, "--test-fraction", "0"},
                      dir, &log),
              0)
        << log;
  const auto hash_of = [](const fs::path& w) {
    return config::load_yaml_file(w / "summary.json")["provenance"]["config_hash"]
        .as<std::string>();
  };
  EXPECT_EQ(hash_of(world), hash_of(again));  // the output folder is not part of it
  EXPECT_NE(hash_of(again), hash_of(other));
  // mvcnet-track records the tracker's resolved config and the camera it used.
  const auto scene = world / "scene_000";
  ASSERT_EQ(run_cli("mvcnet-track",
                    {"--tum", scene.string(), "--out", (dir / "track").string(), "--keyframe-every",
                     "3", "--radius", "1"},
                    dir, &log),
            0)
      << log;
  const auto track = config::load_yaml_file(dir / "track" / "summary.json");
  EXPECT_NE(track["provenance"]["command_line"].as<std::string>().find("mvcnet-track"),
            std::string::npos);
  EXPECT_EQ(track["camera"]["source"].as<std::string>(), "camera.yaml");
  EXPECT_FALSE(track["camera"]["assumed"].as<bool>());
  EXPECT_EQ(log.find("no camera.yaml"), std::string::npos) << log;
}

// mvcnet-eval's third form: per-vertex labels by the ScanNet benchmark's rules, the
// hand-computed case of VertexLabels.TheBenchmarksRulesOnAHandComputedCase through the tool.
TEST(ToolInterface, EvalScoresVertexLabelFolders) {
  const auto dir = fresh_run_dir("mvcnet_tool_interface", "vertex");
  fs::create_directories(dir / "pred");
  fs::create_directories(dir / "gt");
  std::ofstream(dir / "classes.txt") << "bed\nbooks\nceiling\n";
  std::ofstream(dir / "gt" / "a.txt") << "1\n1\n2\n0\n3\n5\n";
  std::ofstream(dir / "pred" / "a.txt") << "1\n2\n2\n3\n0\n1\n";
  std::ofstream(dir / "gt" / "b.txt") << "2\n3\n";
  std::ofstream(dir / "pred" / "b.txt") << "7\n3\n";
  std::string log;
  ASSERT_EQ(run_cli("mvcnet-eval",
                    {"--vertex-pred", (dir / "pred").string(), "--vertex-gt", (dir / "gt").string(),
                     "--classes", (dir / "classes.txt").string(), "--out", (dir / "out").string()},
                    dir, &log),
            0)
      << log;
  // mean (1/2 + 1/3 + 1/2) / 3 = 44.44 %; IoU 50.00, 33.33, 50.00.
  EXPECT_NE(log.find("| 44.44 | 50.00 | 33.33 | 50.00 |"), std::string::npos) << log;
  const auto r = config::load_yaml_file(dir / "out" / "report.json");
  EXPECT_NEAR(r["mean_iou"].as<double>(), 4.0 / 9, 1e-9);  // JSON numbers carry 10 digits
  EXPECT_EQ(r["ignored"].as<int>(), 2);
  EXPECT_TRUE(r["provenance"]["command_line"].as<std::string>().find("--vertex-pred") !=
              std::string::npos);
  EXPECT_EQ(run_cli("mvcnet-eval", {"--vertex-pred", (dir / "pred").string()}, dir, &log), 2)
      << log;
  fs::remove(dir / "pred" / "b.txt");
  EXPECT_EQ(run_cli("mvcnet-eval",
                    {"--vertex-pred", (dir / "pred").string(), "--vertex-gt", (dir / "gt").string(),
                     "--classes", (dir / "classes.txt").string()},
                    dir, &log),
            1);
  EXPECT_NE(log.find("b.txt: missing"), std::string::npos) << log;
}

// Without camera.yaml a recording was read at TUM's depth scale and 525 px without a
// word: now a warning names the assumed values and summary.json records them; --camera
// names a camera file explicitly.
TEST(ToolInterface, AFolderWithoutCameraYamlWarnsAndCameraNamesOne) {
  const auto dir = fresh_run_dir("mvcnet_tool_interface", "camera");
  fs::create_directories(dir);
  std::string log;
  const auto world = dir / "world";
  // 640x480: the size the assumed default intrinsics are for.
  ASSERT_EQ(run_cli("mvcnet-synth",
                    {"--out", world.string(), "--scenes", "1", "--frames", "3", "--width", "640",
                     "--height", "480", "--test-fraction", "0", "--no-progress"},
                    dir, &log),
            0)
      << log;
  const auto scene = world / "scene_000";
  fs::rename(scene / "camera.yaml", dir / "my_camera.yaml");
  ASSERT_EQ(run_cli("mvcnet-track",
                    {"--tum", scene.string(), "--out", (dir / "assumed").string(),
                     "--keyframe-every", "3", "--radius", "1"},
                    dir, &log),
            0)
      << log;
  EXPECT_NE(log.find("no camera.yaml (and no --camera): assuming depth_scale 5000"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("fx 525"), std::string::npos) << log;
  auto summary = config::load_yaml_file(dir / "assumed" / "summary.json");
  EXPECT_TRUE(summary["camera"]["assumed"].as<bool>());
  EXPECT_EQ(summary["camera"]["depth_scale"].as<double>(), 5000);
  EXPECT_EQ(summary["camera"]["fx"].as<double>(), 525);
  ASSERT_EQ(run_cli("mvcnet-track",
                    {"--tum", scene.string(), "--out", (dir / "given").string(), "--camera",
                     (dir / "my_camera.yaml").string(), "--keyframe-every", "3", "--radius", "1"},
                    dir, &log),
            0)
      << log;
  EXPECT_EQ(log.find("no camera.yaml"), std::string::npos) << log;
  summary = config::load_yaml_file(dir / "given" / "summary.json");
  EXPECT_FALSE(summary["camera"]["assumed"].as<bool>());
  EXPECT_EQ(summary["camera"]["source"].as<std::string>(), (dir / "my_camera.yaml").string());
  const auto written = config::load_yaml_file(dir / "my_camera.yaml");
  EXPECT_EQ(summary["camera"]["fx"].as<double>(), written["fx"].as<double>());
  // --evaluate is a flag: the folder's own groundtruth.txt; none there is a usage error.
  ASSERT_EQ(run_cli("mvcnet-track",
                    {"--tum", scene.string(), "--out", (dir / "scored").string(), "--camera",
                     (dir / "my_camera.yaml").string(), "--keyframe-every", "3", "--evaluate"},
                    dir, &log),
            0)
      << log;
  EXPECT_TRUE(fs::exists(dir / "scored" / "evaluation.json"));
  fs::remove(scene / "groundtruth.txt");
  EXPECT_EQ(run_cli("mvcnet-track",
                    {"--tum", scene.string(), "--out", (dir / "unscored").string(), "--camera",
                     (dir / "my_camera.yaml").string(), "--evaluate"},
                    dir, &log),
            2)
      << log;
  EXPECT_NE(log.find("has no groundtruth.txt"), std::string::npos) << log;
}

}  // namespace
}  // namespace mvcnet::test
