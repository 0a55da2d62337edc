#pragma once
// Every YAML (and JSON) file the project reads goes through here: yaml-cpp accepts a
// mapping that repeats a key (a lookup then finds the first, an iteration both), and our
// readers disagreed on which one counted. A repeated key is refused, naming the file, the
// key path and both lines.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace mvcnet::config {

// A file that is not YAML, or repeats a key. The message starts with the file's name.
struct YamlError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parses `path` (refusing a missing or unreadable file, invalid YAML and repeated keys).
YAML::Node load_yaml_file(const std::filesystem::path& path);

// Parses `text`; errors start with `origin` (e.g. "--set train.lr=1").
YAML::Node load_yaml_text(const std::string& text, const std::string& origin);

// Throws YamlError when a mapping anywhere in `node` holds one key twice. Line numbers
// are 1-based, as editors show them.
void check_unique_keys(const YAML::Node& node, const std::string& origin);

}  // namespace mvcnet::config
