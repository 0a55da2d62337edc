// Strict YAML configs: base files and overrides, --set, and errors that name the file,
// the key and what was expected.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "../common/documented_defaults.h"
#include "mvcnet/config/config.h"
#include "mvcnet/config/yaml_file.h"
#include "mvcnet/pose/odometry_config.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;
using config::Config;
using config::ConfigError;

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mvcnet_config_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "sub");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  // The message of the ConfigError `f` throws (fails the test when it throws none).
  template <class F>
  std::string error_of(F f) {
    try {
      f();
    } catch (const ConfigError& e) {
      return e.what();
    }
    ADD_FAILURE() << "no ConfigError";
    return "";
  }
  fs::path dir_;
};

TEST_F(ConfigTest, BaseFilesMergeAndTheIncludingFileOverrides) {
  write("sub/base.yaml", "train:\n  lr: 0.001\n  momentum: 0.9\nname: base\n");
  const auto top = write("top.yaml", "base: sub/base.yaml\ntrain:\n  lr: 0.01\n");
  auto c = Config::load(top);
  auto train = c.root().section("train");
  EXPECT_DOUBLE_EQ(train.number("lr", 0, 0, 1), 0.01);       // overridden
  EXPECT_DOUBLE_EQ(train.number("momentum", 0, 0, 1), 0.9);  // inherited
  EXPECT_EQ(c.root().text("name", ""), "base");
  EXPECT_NO_THROW(c.check_all_read());
  // The resolved document holds the merged values and no 'base' key.
  const YAML::Node resolved = YAML::Load(c.to_yaml());
  EXPECT_FALSE(resolved["base"]);
  EXPECT_DOUBLE_EQ(resolved["train"]["lr"].as<double>(), 0.01);
  EXPECT_DOUBLE_EQ(resolved["train"]["momentum"].as<double>(), 0.9);
}

TEST_F(ConfigTest, ErrorsNameTheDeepestFileThatSetTheKey) {
  const auto root = write("root.yaml", "train:\n  optimiser: sgd\n");
  write("mid.yaml", "base: root.yaml\ntrain:\n  lr: 0.1\n");
  auto c = Config::load(write("top.yaml", "base: mid.yaml\n"));
  c.root().section("train").number("lr", 0, 0, 1);
  const std::string e = error_of([&] { c.check_all_read(); });
  EXPECT_NE(e.find(root + ": unknown key 'train.optimiser'"), std::string::npos) << e;
}

TEST_F(ConfigTest, ListsOfBasesApplyInOrder) {
  write("a.yaml", "x: 1\ny: 1\n");
  write("b.yaml", "y: 2\nz: 2\n");
  auto c = Config::load(write("top.yaml", "base: [a.yaml, b.yaml]\nz: 3\n"));
  auto r = c.root();
  EXPECT_EQ(r.integer("x", 0, 0, 9), 1);
  EXPECT_EQ(r.integer("y", 0, 0, 9), 2);
  EXPECT_EQ(r.integer("z", 0, 0, 9), 3);
}

TEST_F(ConfigTest, UnknownKeysAreErrorsNamingTheFileThatSetThem) {
  const auto base = write("base.yaml", "train:\n  lr: 0.001\n  lr_stepp: 5\n");
  auto c = Config::load(write("top.yaml", "base: base.yaml\ntrain:\n  lr: 0.01\n"));
  auto train = c.root().section("train");
  train.number("lr", 0, 0, 1);
  train.integer("lr_step", 30000, 1, 1000000);
  const std::string e = error_of([&] { c.check_all_read(); });
  EXPECT_NE(e.find(base), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'train.lr_stepp'"), std::string::npos) << e;
  EXPECT_NE(e.find("lr_step"), std::string::npos) << e;  // the known keys are listed
}

TEST_F(ConfigTest, WrongTypesAndRangesNameFileKeyAndExpectation) {
  const auto f = write("bad.yaml", "lr: fast\nbatch: 0\nflag: maybe\nmode: blue\nsizes: [1, x]\n");
  auto c = Config::load(f);
  auto r = c.root();
  std::string e = error_of([&] { r.number("lr", 0, 0, 1); });
  EXPECT_NE(e.find(f + ": key 'lr' must be a number in [0, 1], got 'fast'"), std::string::npos)
      << e;
  e = error_of([&] { r.integer("batch", 1, 1, 64); });
  EXPECT_NE(e.find("key 'batch' must be an integer in [1, 64], got '0'"), std::string::npos) << e;
  e = error_of([&] { r.boolean("flag", false); });
  EXPECT_NE(e.find("must be true or false"), std::string::npos) << e;
  e = error_of([&] { r.choice("mode", "red", {"red", "green"}); });
  EXPECT_NE(e.find("must be one of red, green, got 'blue'"), std::string::npos) << e;
  e = error_of([&] { r.integers("sizes", {}, 0, 10); });
  EXPECT_NE(e.find("a list of integers"), std::string::npos) << e;
  // A mapping where a number belongs.
  auto c2 = Config::load(write("map.yaml", "lr:\n  a: 1\n"));
  e = error_of([&] { c2.root().number("lr", 0, 0, 1); });
  EXPECT_NE(e.find("got a mapping"), std::string::npos) << e;
}

TEST_F(ConfigTest, MissingKeysGiveTheDefaults) {
  auto c = Config::load(write("empty.yaml", "# nothing\n"));
  auto r = c.root();
  EXPECT_EQ(r.integer("iterations", 7, 1, 10), 7);
  EXPECT_EQ(r.section("train").text("name", "x"), "x");
  EXPECT_NO_THROW(c.check_all_read());
}

// An empty value is refused, never read as "the default" (issue 14: `--set
// train.iterations=` trained with the built-in default and recorded `~`).
TEST_F(ConfigTest, EmptyValuesAreRefusedNamingTheKey) {
  for (const std::string value : {"", "~", "null"}) {
    Config c = Config::empty();
    c.set("train.iterations=" + value);
    const auto msg = error_of([&] { c.root().section("train").integer("iterations", 7, 1, 100); });
    EXPECT_NE(msg.find("--set train.iterations=" + value), std::string::npos) << msg;
    EXPECT_NE(msg.find("empty value"), std::string::npos) << msg;
  }
  const auto file =
      write("empty.yaml", "a:\n  lr:\n  name: ~\n  on:\n  list:\n  names:\n  pick:\nb:\n");
  Config c = Config::load(file);
  auto a = c.root().section("a");
  for (auto read : std::vector<std::function<void()>>{
           [&] { a.number("lr", 0.1, 0, 1); }, [&] { a.text("name", "x"); },
           [&] { a.boolean("on", true); }, [&] { a.integers("list", {1}, 0, 9); },
           [&] { a.texts("names", {"x"}); },
           [&] {
             a.choice("pick", "x", {"x", "y"});
           },
           [&] { c.root().section("b"); }}) {
    const auto msg = error_of(read);
    EXPECT_NE(msg.find(file), std::string::npos) << msg;
    EXPECT_NE(msg.find("got nothing"), std::string::npos) << msg;
  }
  // A whole section emptied from the command line would reset all its keys.
  Config s = Config::load(write("full.yaml", "train:\n  lr: 0.5\n"));
  s.set("train=");
  EXPECT_NE(error_of([&] { s.root().section("train"); }).find("--set train="), std::string::npos);
}

TEST_F(ConfigTest, SetOverridesAndIsCheckedLikeTheFile) {
  auto c = Config::load(write("top.yaml", "train:\n  lr: 0.001\n"));
  c.set("train.lr=0.05");
  c.set("train.steps=[1, 2]");
  c.set("model.width=0.25");
  EXPECT_DOUBLE_EQ(c.root().section("train").number("lr", 0, 0, 1), 0.05);
  EXPECT_EQ(c.root().section("train").integers("steps", {}, 0, 9), (std::vector<int>{1, 2}));
  // No reader asked for 'model': the error names the --set that gave it.
  const std::string e = error_of([&] { c.check_all_read(); });
  EXPECT_NE(e.find("--set model.width=0.25: unknown key 'model'"), std::string::npos) << e;
  EXPECT_NE(error_of([&] { c.set("novalue"); }).find("expected key=value"), std::string::npos);
  EXPECT_NE(error_of([&] { c.set("a..b=1"); }).find("empty key component"), std::string::npos);
}

TEST_F(ConfigTest, FileErrorsNameTheFile) {
  const std::string missing = (dir_ / "nope.yaml").string();
  EXPECT_NE(error_of([&] { Config::load(missing); }).find(missing + ": config file not found"),
            std::string::npos);
  const auto broken = write("broken.yaml", "a: [1, 2\n");
  EXPECT_NE(error_of([&] { Config::load(broken); }).find(broken + ": not valid YAML"),
            std::string::npos);
  const auto list = write("list.yaml", "- 1\n- 2\n");
  EXPECT_NE(error_of([&] { Config::load(list); }).find("must be a mapping"), std::string::npos);
  write("c1.yaml", "base: c2.yaml\n");
  const auto c2 = write("c2.yaml", "base: c1.yaml\n");
  EXPECT_NE(error_of([&] { Config::load(c2); }).find("base cycle"), std::string::npos);
  const auto nobase = write("nobase.yaml", "base: missing.yaml\n");
  EXPECT_NE(error_of([&] { Config::load(nobase); }).find("missing.yaml: config file not found"),
            std::string::npos);
}

TEST_F(ConfigTest, ARepeatedKeyIsRefusedNamingFileKeyAndBothLines) {
  // A second `train:` section used to replace the first silently (threads: 1 dropped).
  const auto f =
      write("twice.yaml", "train:\n  threads: 1\nmodel:\n  width: 4\ntrain:\n  lr: 0.1\n");
  const auto msg = error_of([&] { Config::load(f); });
  EXPECT_NE(msg.find(f), std::string::npos) << msg;
  EXPECT_NE(msg.find("'train' is given twice (lines 1 and 5)"), std::string::npos) << msg;
  // Nested, in a base file (named, not the including one), and in a --set value.
  write("sub/base.yaml", "train:\n  lr: 0.1\n  lr: 0.2\n");
  const auto top = write("top.yaml", "base: sub/base.yaml\n");
  const auto nested = error_of([&] { Config::load(top); });
  EXPECT_NE(nested.find("sub/base.yaml: key 'train.lr' is given twice (lines 2 and 3)"),
            std::string::npos)
      << nested;
  auto c = Config::load(write("ok.yaml", "train:\n  lr: 0.1\n"));
  const auto set = error_of([&] { c.set("train={lr: 1, lr: 2}"); });
  EXPECT_NE(set.find("--set 'train={lr: 1, lr: 2}'"), std::string::npos) << set;
  EXPECT_NE(set.find("'lr' is given twice"), std::string::npos) << set;
  // The same key in two mappings of a list is not a repeat.
  EXPECT_NO_THROW(config::load_yaml_text("- {a: 1}\n- {a: 2}\n", "list"));
  EXPECT_THROW(config::load_yaml_text("- {a: 1, a: 2}\n", "list"), config::YamlError);
  // The check can fail: a file without a repeat passes it.
  EXPECT_NONFATAL_FAILURE(error_of([&] { Config::load(write("once.yaml", "train:\n  lr: 1\n")); }),
                          "no ConfigError");
}

TEST_F(ConfigTest, TrackConfigDocumentsTheDefaults) {
  // configs/track.yaml lists every odometry and tracker key with its default value.
  const std::string file = std::string(MVCNET_SOURCE_DIR) + "/configs/track.yaml";
  auto c = Config::load(file);
  pose::read_tracker_options(c.root().section("tracker"));
  EXPECT_NO_THROW(c.check_all_read());
  expect_documents_defaults(YAML::LoadFile(file), c, file);
}

TEST_F(ConfigTest, TheDefaultsCheckFindsWrongMissingAndUnreadKeys) {
  auto read = [&](const std::string& text) {
    auto c = Config::load(write("d.yaml", text));
    auto s = c.root().section("s");
    s.number("lr", 0.001, 0, 1);
    s.integers("levels", {4, 2}, 1, 9);
    s.text("name", "run");
    return c;
  };
  auto check = [&](const std::string& text) {
    expect_documents_defaults(YAML::Load(text), read(text), "d.yaml");
  };
  check("s: {lr: 1.0e-3, levels: [4, 2], name: run}\n");  // passes
  EXPECT_NONFATAL_FAILURE(check("s: {lr: 0.01, levels: [4, 2], name: run}\n"),
                          "key 's.lr' is 0.01");
  EXPECT_NONFATAL_FAILURE(check("s: {lr: 0.001, levels: [4, 3], name: run}\n"), "s.levels");
  EXPECT_NONFATAL_FAILURE(check("s: {lr: 0.001, levels: [4, 2]}\n"),
                          "does not document key 's.name'");
  EXPECT_NONFATAL_FAILURE(check("s: {lr: 0.001, levels: [4, 2], name: run, x: 1}\n"),
                          "key 's.x' is read by no reader");
}

TEST_F(ConfigTest, OdometryKeysAreValidated) {
  auto c = Config::load(
      write("t.yaml", "tracker:\n  odometry:\n    levels: 3\n    nu: 10\n    levelz: 2\n"));
  const auto t = pose::read_tracker_options(c.root().section("tracker"));
  EXPECT_EQ(t.odometry.levels, 3);
  EXPECT_EQ(t.odometry.nu, 10);
  EXPECT_NE(error_of([&] { c.check_all_read(); }).find("'tracker.odometry.levelz'"),
            std::string::npos);
  auto bad = Config::load(write("d.yaml", "odometry:\n  min_depth: 2\n  max_depth: 1\n"));
  EXPECT_NE(error_of([&] {
              pose::read_odometry_options(bad.root().section("odometry"));
            }).find("key 'odometry.max_depth' must be above min_depth"),
            std::string::npos);
}

}  // namespace
}  // namespace mvcnet::test
