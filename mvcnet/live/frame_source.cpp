#include "mvcnet/live/frame_source.h"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <thread>

#include "mvcnet/io/image_io.h"

namespace mvcnet::live {
namespace fs = std::filesystem;

FrameSource::FrameSource(const SourceOptions& options, const std::atomic<bool>& stop)
    : o_(options), stop_(stop) {
  if (!(o_.rate >= 0))
    throw std::invalid_argument("--rate must be 0 (as fast as possible) or above");
  if (!o_.follow) {
    dataset_ = data::read_tum_dataset(o_.folder, kMaxPairDt, o_.camera_file);
    if (dataset_.frames.size() < 2)
      throw std::runtime_error(o_.folder +
                               ": needs at least two frames whose rgb.txt and depth.txt entries "
                               "pair up (within 0.02 s), found " +
                               std::to_string(dataset_.frames.size()));
  } else {
    dataset_ = data::read_tum_camera(o_.folder, o_.camera_file);
  }
  start_ = last_growth_ = Clock::now();
}

bool FrameSource::refresh_lists(bool final_pass) {
  const fs::path dir(o_.folder);
  std::error_code ec;
  if (!fs::exists(dir / "rgb.txt", ec) || !fs::exists(dir / "depth.txt", ec)) return false;
  // The last pass also takes a last line without its newline: the recorder has finished.
  const auto rgb = data::read_tum_list((dir / "rgb.txt").string(), !final_pass);
  const auto depth = data::read_tum_list((dir / "depth.txt").string(), !final_pass);
  last_poll_ = Clock::now();
  if (rgb.size() != rgb_lines_ || depth.size() != depth_lines_) last_growth_ = Clock::now();
  rgb_lines_ = rgb.size();
  depth_lines_ = depth.size();
  if (rgb.empty() || depth.empty()) return false;
  const double settled = std::min(rgb.back().first, depth.back().first) - kSettleSeconds;
  bool released = false;
  for (const auto& [i, j] : data::associate(rgb, depth, kMaxPairDt)) {
    const double t = rgb[i].first;
    if (released_.count(t)) continue;
    if (!final_pass && std::max(t, depth[j].first) > settled) continue;
    // Paired only after a later frame went out, or with a depth image already used: left
    // out (the association changed under entries that came late).
    if (t < last_released_ || released_depth_.count(depth[j].first)) {
      released_.insert(t);
      ++late_pairs_;
      spdlog::warn(
          "{}/rgb.txt: the frame at {} paired after a later one was processed, or with a depth "
          "image already used; left out",
          o_.folder, data::format_timestamp(t));
      continue;
    }
    pending_.push_back(
        {{t, depth[j].first, rgb[i].second, depth[j].second, std::nullopt}, Clock::now()});
    released_.insert(t);
    released_depth_.insert(depth[j].first);
    last_released_ = t;
    released = true;
  }
  return released;
}

std::optional<FrameSource::Pending> FrameSource::next_entry() {
  if (!o_.follow) {
    if (next_ >= dataset_.frames.size()) return std::nullopt;
    return Pending{dataset_.frames[next_++], Clock::now()};
  }
  // Frames still pending: the lists are read again once a poll interval has passed, so
  // that each frame's arrival is stamped near the moment its line appeared.
  if (!pending_.empty() && !ended_ &&
      std::chrono::duration<double>(Clock::now() - last_poll_).count() >= o_.poll_seconds) {
    std::error_code ec;
    const bool end = fs::exists(fs::path(o_.folder) / kEndMarker, ec);
    refresh_lists(end);
    ended_ = end;
  }
  while (pending_.empty()) {
    if (ended_ || stop_) return std::nullopt;
    std::error_code ec;
    const bool end = fs::exists(fs::path(o_.folder) / kEndMarker, ec);
    // The marker first, then the lists: every line written before the marker is read.
    refresh_lists(end);
    if (end) {
      ended_ = true;
      break;
    }
    if (pending_.empty()) {
      if (std::chrono::duration<double>(Clock::now() - last_growth_).count() > o_.idle_timeout) {
        spdlog::info("{}: no new frames for {} s: the recording has ended", o_.folder,
                     o_.idle_timeout);
        // What is paired so far is final now.
        refresh_lists(true);
        ended_ = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(o_.poll_seconds));
    }
  }
  if (pending_.empty()) return std::nullopt;
  const Pending f = pending_.front();
  pending_.erase(pending_.begin());
  return f;
}

std::optional<StreamFrame> FrameSource::next() {
  if (stop_) return std::nullopt;
  const auto pending = next_entry();
  if (!pending) exhausted_ = !stop_;
  if (!pending || stop_) return std::nullopt;
  const data::TumFrame* entry = &pending->entry;
  StreamFrame f;
  f.index = index_++;
  f.entry = *entry;
  if (!started_) {
    started_ = true;
    first_time_ = entry->rgb_time;
    start_ = Clock::now();
  }
  if (!o_.follow && o_.rate > 0) {
    // Capped at a year: a tiny rate must not overflow the clock.
    const double wait = std::min((entry->rgb_time - first_time_) / o_.rate, 3.2e7);
    const auto due =
        start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait));
    while (Clock::now() < due && !stop_)
      std::this_thread::sleep_until(std::min(due, Clock::now() + std::chrono::milliseconds(50)));
    if (stop_) return std::nullopt;
    f.arrival = due;
  } else {
    f.arrival = o_.follow ? pending->released : Clock::now();
  }
  const fs::path dir(o_.folder);
  f.bgr = io::read_color((dir / entry->rgb).string());
  f.depth = io::read_depth((dir / entry->depth).string(), dataset_.depth_scale);
  return f;
}

}  // namespace mvcnet::live
