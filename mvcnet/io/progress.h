// A one-line progress bar on stderr (rate and ETA), redrawn at most 10 times a second;
// plain log lines instead when stderr is not a terminal.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace mvcnet::io {

class Progress {
 public:
  Progress(std::string what, int64_t total, std::string unit, bool enabled = true);
  // The process-wide switch behind every tool's --no-progress: false makes every bar
  // (enabled or not) a disabled one.
  static void set_enabled(bool enabled);
  void advance(int64_t n = 1, const std::string& note = "");
  void finish();
  double rate() const;  // units per second so far
  ~Progress();

 private:
  void draw(bool final_line);
  std::string what_, unit_, note_;
  int64_t total_, done_ = 0;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool tty_, enabled_, finished_ = false;
};

}  // namespace mvcnet::io
