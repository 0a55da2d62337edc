#include "mvcnet/io/provenance.h"

#include <torch/version.h>

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <mutex>

#include "mvcnet/io/version_info.h"

namespace mvcnet::io {
namespace {

struct Recorded {
  std::mutex mutex;
  std::string command_line, config;
};

Recorded& recorded() {
  static Recorded r;
  return r;
}

// POSIX shell quoting: an argument with anything but safe characters goes in single
// quotes, so the recorded line can be pasted back into a shell.
std::string shell_quoted(const std::string& a) {
  if (a.empty()) return "''";
  bool safe = true;
  for (const unsigned char c : a)
    safe =
        safe && (std::isalnum(c) || std::string("@%+=:,./_-").find(char(c)) != std::string::npos);
  if (safe) return a;
  std::string q = "'";
  for (const char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

std::string project_version() { return kProjectVersion; }
std::string project_commit() { return kProjectCommit; }
std::string libtorch_version() { return TORCH_VERSION; }

std::string version_line(const std::string& tool) {
  return tool + " " + project_version() + " (commit " + project_commit() + ", LibTorch " +
         libtorch_version() + ")";
}

void record_command_line(int argc, const char* const* argv) {
  std::string line;
  for (int i = 0; i < argc; ++i) line += (i ? " " : "") + shell_quoted(argv[i]);
  std::lock_guard<std::mutex> lock(recorded().mutex);
  recorded().command_line = line;
}

void record_resolved_config(const std::string& text) {
  std::lock_guard<std::mutex> lock(recorded().mutex);
  recorded().config = text;
}

std::string recorded_command_line() {
  std::lock_guard<std::mutex> lock(recorded().mutex);
  return recorded().command_line;
}

std::string fnv1a64_hex(const std::string& text) {
  // Offset basis and prime of 64-bit FNV-1a (Fowler, Noll, Vo; IETF draft-eastlake-fnv).
  uint64_t h = 14695981039346656037ull;
  for (const unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

Json provenance_json() {
  std::string line, config;
  {
    std::lock_guard<std::mutex> lock(recorded().mutex);
    line = recorded().command_line;
    config = recorded().config;
  }
  return Json::object()
      .set("version", project_version())
      .set("commit", project_commit())
      .set("libtorch", libtorch_version())
      .set("command_line", line)
      .set("config_hash", fnv1a64_hex(config));
}

}  // namespace mvcnet::io
