// What every tool shares: --help with every default, --version, --threads,
// --no-progress, the exit codes, and the provenance its outputs carry
// (docs/tools.md, "Conventions").
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

namespace mvcnet::cli {

// The exit codes of every tool (docs/tools.md, "Exit codes").
enum Exit : int {
  kSuccess = 0,
  kFailed = 1,    // the run failed: bad data, a refused output folder, an I/O error, ...
  kUsage = 2,     // a usage or config error: CLI11's parse errors, bad values, bad YAML keys
  kDiverged = 3,  // mvcnet-train: the loss became non-finite
};

// A bad argument found after parsing (a combination CLI11 cannot check): exit code 2.
struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

class Tool {
 public:
  Tool(std::string name, const std::string& description);
  CLI::App& app() { return app_; }
  const std::string& name() const { return name_; }

  // --threads N (0: all cores). Applied by apply_threads() unless the tool applies it.
  void add_threads(const std::string& help = "CPU threads (0: all cores)");
  int threads() const { return threads_; }
  void apply_threads() const;
  // --no-progress: every progress bar of the run becomes plain log lines' absence.
  void add_no_progress();
  bool progress() const { return !no_progress_; }

  // Parses the command line. Returns the exit code when the tool must stop here (0 after
  // --help / --version, 2 after a parse error, its message printed), else nullopt; then
  // the command line and the options' values are recorded for the outputs' provenance.
  std::optional<int> parse(int argc, char** argv);

  // Runs the tool's work, turning what it throws into a logged error and an exit code:
  // UsageError and config::ConfigError (--config, --set) 2, anything else 1.
  int run(const std::function<int()>& body) const;

 private:
  std::string name_;
  CLI::App app_;
  int threads_ = 0;
  bool no_progress_ = false;
};

}  // namespace mvcnet::cli
