// Where an output came from: the project's version and commit, the LibTorch it ran on,
// the command line and a hash of the resolved configuration. Every tool records its
// invocation once (mvcnet::cli::Tool); every summary.json / report.json carries
// provenance_json() under "provenance" (docs/tools.md, "Provenance").
#pragma once

#include <string>

#include "mvcnet/io/json.h"

namespace mvcnet::io {

std::string project_version();  // the CMake project's VERSION, e.g. "0.9.0"
// The git commit the build was made from (12 hex digits, "+dirty" when tracked files had
// changes), or "unknown" outside a git checkout.
std::string project_commit();
std::string libtorch_version();  // e.g. "1.13.0"
// "mvcnet-map 0.9.0 (commit 0123456789ab, LibTorch 1.13.0)": what --version prints.
std::string version_line(const std::string& tool);

// The command line (arguments shell-quoted where they need it), kept for the outputs.
void record_command_line(int argc, const char* const* argv);
// The configuration the run resolved (the YAML after bases and --set, or for a tool
// without a config file its options with their values), hashed into the outputs.
void record_resolved_config(const std::string& text);
std::string recorded_command_line();  // "" when no tool recorded one (a library caller)

// FNV-1a, 64 bits, as 16 hex digits: identifies a configuration, not a security hash.
std::string fnv1a64_hex(const std::string& text);

// {"version", "commit", "libtorch", "command_line", "config_hash"}.
Json provenance_json();

}  // namespace mvcnet::io
