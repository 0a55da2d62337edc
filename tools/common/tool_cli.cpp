#include "tool_cli.h"

#include <ATen/Parallel.h>
#include <c10/util/Exception.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <sstream>
#include <thread>

#include "mvcnet/config/config.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/provenance.h"

namespace mvcnet::cli {

namespace {
constexpr const char* kExitCodes =
    "Exit codes: 0 success, 1 the run failed, 2 usage or config error, 3 training diverged "
    "(mvcnet-train). docs/tools.md has every option and output.";
}

Tool::Tool(std::string name, const std::string& description)
    : name_(std::move(name)), app_(description, name_) {
  app_.option_defaults()->always_capture_default();
  app_.set_version_flag("--version", io::version_line(name_), "print version, commit and LibTorch");
  app_.footer(kExitCodes);
}

void Tool::add_threads(const std::string& help) {
  app_.add_option("--threads", threads_, help)->check(CLI::Range(0, 4096));
}

void Tool::apply_threads() const {
  // ATen's default may count physical cores only; 0 means every hardware thread.
  at::set_num_threads(threads_ > 0 ? threads_
                                   : int(std::max(1u, std::thread::hardware_concurrency())));
}

void Tool::add_no_progress() {
  app_.add_flag("--no-progress", no_progress_, "no progress bar (log lines only)");
}

std::optional<int> Tool::parse(int argc, char** argv) {
  try {
    app_.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app_.exit(e);  // prints help, the version or the error
    return code == 0 ? kSuccess : kUsage;
  }
  io::record_command_line(argc, argv);
  // The options with their values (CLI11's TOML form, one "key=value" a line), without
  // the output folder: one configuration written to two folders hashes the same.
  std::istringstream options(
      app_.config_to_str(/*default_also=*/true, /*write_description=*/false));
  std::string resolved;
  for (std::string line; std::getline(options, line);)
    if (line.rfind("out=", 0) != 0) resolved += line + "\n";
  io::record_resolved_config(resolved);
  io::Progress::set_enabled(!no_progress_);
  return std::nullopt;
}

int Tool::run(const std::function<int()>& body) const {
  try {
    return body();
  } catch (const UsageError& e) {
    spdlog::error("{}", e.what());
    return kUsage;
  } catch (const config::ConfigError& e) {
    spdlog::error("{}", e.what());
    return kUsage;
  } catch (const c10::Error& e) {
    spdlog::error("{}", e.what_without_backtrace());
    return kFailed;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kFailed;
  }
}

}  // namespace mvcnet::cli
