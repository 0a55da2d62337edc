// Strictly read YAML configuration.
//
// A config may name base files (`base: file.yaml`, or a list, relative to the including
// file) whose keys it overrides, mappings merged key by key; keys may also be overridden
// from the command line (`--set train.lr=0.01`). Readers ask for keys through Section,
// with a default, a type and a range; Config::check_all_read() then reports every key
// that no reader asked for, so a typo is an error rather than a silently ignored setting.
// Errors name the file (or --set) that gave the key, its dotted path and what was
// expected. Paths in configs are taken as written: relative ones are relative to the
// working directory, as in the PyTorch codebases users know.
#pragma once

#include <yaml-cpp/yaml.h>

#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace mvcnet::config {

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Section;

class Config {
 public:
  // Reads `path` and its base files; errors name the file (missing, unreadable, not YAML,
  // not a mapping, an include cycle).
  static Config load(const std::string& path);
  // An empty configuration (every reader gets its defaults).
  static Config empty(const std::string& name = "(defaults)");
  // `dotted.key=value`; value parsed as YAML (a number, true/false, a string, [a, b]).
  void set(const std::string& assignment);

  Section root();
  // Every key present that no reader asked for is an error, naming file and key, and
  // listing the keys that are known at that place.
  void check_all_read() const;
  // The merged configuration as YAML (what a run records as config.resolved.yaml).
  std::string to_yaml() const;
  // The fallback each reader gave for each key it asked for (dotted path -> value): the
  // code's defaults, which a documenting file such as configs/base.yaml must repeat.
  const std::map<std::string, YAML::Node>& fallbacks() const { return state_->fallbacks; }

 private:
  friend class Section;
  struct State {
    std::string file;                                    // the top-level file
    YAML::Node tree;                                     // merged
    std::map<std::string, std::string> origin;           // dotted path -> file or "--set ..."
    std::set<std::string> read;                          // dotted paths asked for and present
    std::map<std::string, std::set<std::string>> known;  // parent path -> keys asked for
    std::map<std::string, YAML::Node> fallbacks;         // dotted path -> the reader's default
  };
  std::shared_ptr<State> state_;
};

// A mapping inside the configuration (the root or a nested section). Every getter
// accepts a missing key (the default applies) and rejects a wrong type or range.
class Section {
 public:
  bool has(const std::string& key) const;
  double number(const std::string& key, double fallback, double lo, double hi);
  int integer(const std::string& key, int fallback, int lo, int hi);
  bool boolean(const std::string& key, bool fallback);
  std::string text(const std::string& key, const std::string& fallback);
  std::string choice(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& allowed);
  std::vector<int> integers(const std::string& key, const std::vector<int>& fallback, int lo,
                            int hi);
  std::vector<double> numbers(const std::string& key, const std::vector<double>& fallback,
                              double lo, double hi);
  std::vector<std::string> texts(const std::string& key, const std::vector<std::string>& fallback);
  // A nested mapping; a missing one is empty (its readers get their defaults).
  Section section(const std::string& key);
  // "file: key 'a.b'" for messages about a value that passed the type check but is
  // inconsistent with another.
  std::string where(const std::string& key) const;

 private:
  friend class Config;
  Section(std::shared_ptr<Config::State> state, YAML::Node node, std::string path);
  // Marks the key known (with the reader's fallback; none for sections) and, when
  // present, read.
  YAML::Node lookup(const std::string& key, const YAML::Node* fallback);
  [[noreturn]] void fail(const std::string& key, const std::string& expected,
                         const YAML::Node& got) const;
  std::shared_ptr<Config::State> state_;
  YAML::Node node_;
  std::string path_;
};

}  // namespace mvcnet::config
