// Provenance (io/provenance.h): the hash against FNV-1a's published test vectors, the
// command line quoted so that a shell reads it back as the same arguments.
#include <gtest/gtest.h>

#include <regex>

#include "mvcnet/config/yaml_file.h"
#include "mvcnet/io/provenance.h"

namespace mvcnet::test {
namespace {

TEST(Provenance, TheConfigHashIsFnv1a64) {
  // Test vectors of the FNV reference (Fowler, Noll, Vo: isthe.com/chongo/tech/comp/fnv).
  EXPECT_EQ(io::fnv1a64_hex(""), "cbf29ce484222325");
  EXPECT_EQ(io::fnv1a64_hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(io::fnv1a64_hex("foobar"), "85944171f73967e8");
}

TEST(Provenance, TheCommandLineIsRecordedShellQuoted) {
  const char* argv[] = {"mvcnet-map", "--out", "my maps/a", "--set", "x='y'", "--scene", ""};
  io::record_command_line(7, argv);
  EXPECT_EQ(io::recorded_command_line(),
            "mvcnet-map --out 'my maps/a' --set 'x='\\''y'\\''' --scene ''");
  io::record_resolved_config("map:\n  voxel_size: 0.02\n");
  const auto p = config::load_yaml_text(io::provenance_json().dump(), "provenance");
  EXPECT_EQ(p["command_line"].as<std::string>(), io::recorded_command_line());
  EXPECT_EQ(p["config_hash"].as<std::string>(), io::fnv1a64_hex("map:\n  voxel_size: 0.02\n"));
  EXPECT_EQ(p["version"].as<std::string>(), io::project_version());
  EXPECT_TRUE(std::regex_match(p["commit"].as<std::string>(),
                               std::regex("[0-9a-f]{12}(\\+dirty)?|unknown")));
  EXPECT_EQ(io::version_line("mvcnet-map"), "mvcnet-map " + io::project_version() + " (commit " +
                                                io::project_commit() + ", LibTorch " +
                                                io::libtorch_version() + ")");
}

}  // namespace
}  // namespace mvcnet::test
