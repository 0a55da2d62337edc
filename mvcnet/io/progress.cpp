#include "mvcnet/io/progress.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

namespace mvcnet::io {
namespace {
std::atomic<bool>& enabled_by_tool() {
  static std::atomic<bool> enabled{true};
  return enabled;
}
}  // namespace

Progress::Progress(std::string what, int64_t total, std::string unit, bool enabled)
    : what_(std::move(what)),
      unit_(std::move(unit)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_),
      tty_(isatty(2)),
      enabled_(enabled && enabled_by_tool().load()) {}

void Progress::set_enabled(bool enabled) { enabled_by_tool() = enabled; }

Progress::~Progress() { finish(); }

double Progress::rate() const {
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  return s > 0 ? done_ / s : 0;
}

void Progress::advance(int64_t n, const std::string& note) {
  done_ += n;
  note_ = note;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  if (since >= (tty_ ? 0.1 : 5.0) || done_ >= total_) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  draw(true);
}

void Progress::draw(bool final_line) {
  if (!enabled_) return;
  const double r = rate();
  const double eta = r > 0 ? (total_ - done_) / r : 0;
  const int width = 24, filled = total_ > 0 ? int(width * double(done_) / double(total_)) : width;
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "%s%s [%s] %ld/%ld %s, %.1f %s/s, ETA %.0f s%s%s%s", tty_ ? "\r" : "",
               what_.c_str(), bar.c_str(), long(done_), long(total_), unit_.c_str(), r,
               unit_.c_str(), eta, note_.empty() ? "" : ", ", note_.c_str(),
               tty_ && !final_line ? "\033[K" : "\n");
  if (tty_ && final_line) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace mvcnet::io
