// Where mvcnet-live's frames come from: a folder in the TUM layout, played at its
// timestamps' rate (or as fast as the pipeline takes them), or followed while a recorder
// writes it. Each frame is decoded here (colour and metric depth), stamped with the
// moment it arrived, and numbered in arrival order.
//
// Following a folder (--follow): rgb.txt and depth.txt are read again every poll; only
// complete lines count (a recorder writes each image before the line naming it).
// Colour and depth are paired by the TUM association rule (data::associate); a pair is
// released once both lists reach kSettleSeconds past it, so that no later entry could
// still change it (at 30 Hz entries are 33 ms apart, beyond the 0.02 s window; a pair
// that would reuse a released frame's colour or depth, or that comes before one, is left
// out with a warning and counted). The lists are polled every `poll_seconds` while frames
// are pending too, and a frame's arrival is when a poll first released it. The recording
// has ended when the folder holds a file named kEndMarker (then every remaining pair is
// released, a last line without its newline included), or when neither list has grown
// for `idle_timeout` seconds. The lists are read whole at each poll (their length is the
// recording's), and the released timestamps are kept (16 bytes a frame).
#pragma once

#include <atomic>
#include <chrono>
#include <optional>
#include <set>
#include <string>

#include <opencv2/core.hpp>

#include "mvcnet/data/tum_dataset.h"

namespace mvcnet::live {

using Clock = std::chrono::steady_clock;

struct StreamFrame {
  int index = 0;              // in arrival order, from 0
  data::TumFrame entry;       // timestamps and the paths relative to the folder
  cv::Mat bgr;                // CV_8UC3
  cv::Mat depth;              // CV_32F metres (0 = missing), as io::read_depth gives it
  Clock::time_point arrival;  // when the frame was due (playback) or seen (follow)
};

struct SourceOptions {
  std::string folder;
  std::string camera_file;  // instead of the folder's camera.yaml (mvcnet-track's --camera)
  // Playback speed: 1 = the timestamps' rate, 2 = twice as fast, 0 = as fast as the
  // pipeline takes the frames.
  double rate = 0;
  bool follow = false;
  double idle_timeout = 10;  // seconds (follow)
  double poll_seconds = 0.01;
};

class FrameSource {
 public:
  static constexpr const char* kEndMarker = "recording.done";
  // Pairs closer than this to the end of either list wait for more entries (follow): five
  // times the association window (data::read_tum_dataset's 0.02 s).
  static constexpr double kSettleSeconds = 0.1;
  static constexpr double kMaxPairDt = 0.02;  // seconds, data::read_tum_dataset's

  // `stop` ends the stream early (SIGINT): next() returns nullopt.
  FrameSource(const SourceOptions& options, const std::atomic<bool>& stop);
  // The camera, depth scale and folder (its `frames` are empty while following).
  const data::TumDataset& dataset() const { return dataset_; }
  // The next frame, once it is due; nullopt at the end of the stream (or on stop).
  std::optional<StreamFrame> next();
  // Pairs the follow mode saw only after a later one had been released (left out).
  int late_pairs() const { return late_pairs_; }
  // Whether next() returned nullopt because the stream ended (not because of `stop`).
  bool exhausted() const { return exhausted_; }

 private:
  struct Pending {
    data::TumFrame entry;
    Clock::time_point released;
  };
  std::optional<Pending> next_entry();
  bool refresh_lists(bool final_pass);  // follow: true when new pairs were released
  SourceOptions o_;
  const std::atomic<bool>& stop_;
  data::TumDataset dataset_;
  std::vector<Pending> pending_;   // follow: released, not yet handed out
  size_t next_ = 0;                // playback: the next frame of dataset_.frames
  double last_released_ = -1e300;  // follow: the rgb time of the last pair released
  std::set<double> released_, released_depth_;
  Clock::time_point last_poll_;
  size_t rgb_lines_ = 0, depth_lines_ = 0;
  bool ended_ = false, exhausted_ = false;
  int index_ = 0, late_pairs_ = 0;
  Clock::time_point start_, last_growth_;
  double first_time_ = 0;
  bool started_ = false;
};

}  // namespace mvcnet::live
