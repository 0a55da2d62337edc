// Frame-to-frame odometry at 640x480: ours (both objectives) against OpenCV contrib's
// RgbdOdometry, RgbdICPOdometry and FastICPOdometry and Open3D's RGB-D odometry with its
// hybrid term (default parameters) on the same frames, in one run: relative pose error
// per frame (RMSE), ATE after rigid alignment, ms per frame pair (the fastest of --reps
// passes over the sequence, for every method alike: the errors are the same in each
// pass, the time on a shared machine is not).
// Usage: mvcnet_bench_odometry [--threads N] [--reps 3] [--data ../shared/data] [--json FILE]
//                              [--variant "key=value;key=value" ...]  (an extra row of
//                              ours per --variant, with these tracker.odometry keys, e.g.
//                              "geometric_weight=3;subsample=[2, 2, 1]": for choosing defaults)
#include <ATen/Parallel.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>
#ifdef MVCNET_BENCH_OPEN3D
#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/pipelines/odometry/Odometry.h>
#endif

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "../common/synthetic_world.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/pose/dense_odometry.h"
#include "mvcnet/pose/odometry_config.h"
#include "mvcnet/pose/track_dataset.h"
#include "mvcnet/pose/trajectory_metrics.h"

namespace {

namespace fs = std::filesystem;
using namespace mvcnet;

struct Frame {
  cv::Mat bgr, gray, depth;
};

struct Row {
  std::string sequence, method;
  double rpe_t, rpe_r, ate, ms;
  int failures;
};

geometry::Pose from_cv(const cv::Mat& Rt) {
  geometry::Pose T = geometry::Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = Rt.at<double>(r, c);
  return T;
}

Row evaluate_once(const std::string& name, const std::string& method, const data::TumDataset& d,
                  const std::vector<Frame>& frames,
                  const std::function<bool(int, geometry::Pose&, const geometry::Pose&)>& step) {
  pose::Trajectory est{{d.frames[0].rgb_time, geometry::Pose::Identity()}}, truth;
  for (const auto& f : d.frames)
    if (f.T_world_cam) truth.push_back({f.rgb_time, *f.T_world_cam});
  geometry::Pose motion = geometry::Pose::Identity();
  int failures = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 1; i < int(frames.size()); ++i) {
    geometry::Pose T_cur_prev = motion;
    if (step(i, T_cur_prev, motion))
      motion = T_cur_prev;
    else
      ++failures;  // keep the previous motion
    est.push_back({d.frames[i].rgb_time, est.back().second * motion.inverse()});
  }
  const double ms = 1e3 *
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() /
                    (frames.size() - 1);
  const auto rpe = pose::relative_pose_error(est, truth, 0, 1);
  const auto ate = pose::absolute_trajectory_error(est, truth);
  return {name, method, rpe.translation_rmse, rpe.rotation_rmse_deg, ate.rmse, ms, failures};
}

int reps = 3;

#ifdef MVCNET_BENCH_OPEN3D
// Open3D's RGB-D image (intensity in [0, 1], depth in metres) from our frame, the depth
// passed as float metres (scale 1) so that it keeps TUM's 0.2 mm steps; its truncation is
// set to the odometry option's depth_max so that only the option decides.
std::shared_ptr<open3d::geometry::RGBDImage> to_open3d(const Frame& frame) {
  open3d::geometry::Image color, depth;
  color.Prepare(frame.bgr.cols, frame.bgr.rows, 3, 1);
  cv::Mat rgb(frame.bgr.rows, frame.bgr.cols, CV_8UC3, color.data_.data());
  cv::cvtColor(frame.bgr, rgb, cv::COLOR_BGR2RGB);
  depth.Prepare(frame.depth.cols, frame.depth.rows, 1, 4);
  cv::Mat metres(frame.depth.rows, frame.depth.cols, CV_32F, depth.data_.data());
  frame.depth.copyTo(metres);
  return open3d::geometry::RGBDImage::CreateFromColorAndDepth(
      color, depth, 1.0, open3d::pipelines::odometry::OdometryOption().depth_max_, true);
}
#endif

Row evaluate(const std::string& name, const std::string& method, const data::TumDataset& d,
             const std::vector<Frame>& frames,
             const std::function<bool(int, geometry::Pose&, const geometry::Pose&)>& step) {
  Row best = evaluate_once(name, method, d, frames, step);
  for (int rep = 1; rep < reps; ++rep) {
    const Row row = evaluate_once(name, method, d, frames, step);
    if (row.ms < best.ms) best = row;
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2;
  std::string data_dir = "../shared/data", json;
  std::vector<std::string> variant_settings;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--threads"))
      threads = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--data"))
      data_dir = argv[i + 1];
    else if (!std::strcmp(argv[i], "--reps"))
      reps = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--json"))
      json = argv[i + 1];
    else if (!std::strcmp(argv[i], "--variant"))
      variant_settings.push_back(argv[i + 1]);
  }
  at::set_num_threads(threads);
  cv::setNumThreads(threads);
  std::vector<std::string> sequences;
  for (const char* s : {"tum_fr1_rpy_400", "tum_fr1_desk_9"})
    if (fs::is_directory(fs::path(data_dir) / s))
      sequences.push_back((fs::path(data_dir) / s).string());
  // A synthetic sequence with true poses, at the same resolution.
  const auto synth =
      test::synthetic_world("bench_odometry", test::world_options(1, 60, 640, 480, /*seed=*/3));
  sequences.push_back((synth / "scene_000").string());

  std::vector<Row> rows;
  for (const auto& dir : sequences) {
    const auto d = data::read_tum_dataset(dir);
    std::vector<Frame> frames;
    for (const auto& f : d.frames) {
      Frame fr;
      fr.bgr = io::read_color((fs::path(dir) / f.rgb).string());
      cv::cvtColor(fr.bgr, fr.gray, cv::COLOR_BGR2GRAY);
      fr.depth = io::read_depth((fs::path(dir) / f.depth).string(), d.depth_scale);
      frames.push_back(fr);
    }
    const std::string name = fs::path(dir).filename() == "scene_000"
                                 ? "synthetic (mvcnet-synth)"
                                 : fs::path(dir).filename().string();
    // Ours. Frames are converted once, before timing, as the peers' gray images are.
    // With the frames' timestamps each depth map is moved to its colour instant (the
    // peers have no such input); the second row leaves that off.
    std::vector<pose::RgbdFrame> rgbd;
    for (size_t i = 0; i < frames.size(); ++i) rgbd.push_back(pose::read_tum_frame(d, i));
    struct Variant {
      std::string method;
      pose::OdometryOptions options;
    };
    std::vector<Variant> variants;
    const pose::OdometryOptions defaults;
    for (const auto objective : {pose::Objective::kJoint, pose::Objective::kDvo}) {
      pose::OdometryOptions options;
      options.objective = objective;
      variants.push_back({std::string("mvcnet ") + pose::to_string(objective) +
                              (objective == defaults.objective ? " (default)" : ""),
                          options});
    }
    {
      pose::OdometryOptions options;
      options.compensate_depth_delay = false;
      variants.push_back(
          {std::string("  ") + pose::to_string(options.objective) + " without delay comp.",
           options});
    }
    for (const auto& settings : variant_settings) {
      auto config = config::Config::empty("--variant");
      std::stringstream list(settings);
      for (std::string item; std::getline(list, item, ';');) config.set("odometry." + item);
      const auto options = pose::read_odometry_options(config.root().section("odometry"));
      config.check_all_read();
      variants.push_back({"  " + settings, options});
    }
    for (const auto& variant : variants) {
      pose::DenseOdometry odometry(variant.options);
      rows.push_back(evaluate(name, variant.method, d, frames,
                              [&](int i, geometry::Pose& T, const geometry::Pose& init) {
                                // the pyramid of rgbd[i - 1] is reused
                                odometry.set_reference(rgbd[i - 1]);
                                const auto r = odometry.track(rgbd[i], init);
                                T = r.T_cur_ref;
                                return r.success;
                              }));
    }
    const cv::Mat K = (cv::Mat_<float>(3, 3) << d.camera.fx, 0, d.camera.cx, 0, d.camera.fy,
                       d.camera.cy, 0, 0, 1);
    for (int peer_index = 0; peer_index < 3; ++peer_index) {
      cv::Ptr<cv::rgbd::Odometry> peer;
      const char* method[] = {"OpenCV RgbdOdometry", "OpenCV RgbdICPOdometry",
                              "OpenCV FastICPOdometry"};
      if (peer_index == 0)
        peer = cv::makePtr<cv::rgbd::RgbdOdometry>(K);
      else if (peer_index == 1)
        peer = cv::makePtr<cv::rgbd::RgbdICPOdometry>(K);
      else
        peer = cv::makePtr<cv::rgbd::FastICPOdometry>(K);
      rows.push_back(evaluate(name, method[peer_index], d, frames,
                              [&](int i, geometry::Pose& T, const geometry::Pose&) {
                                cv::Mat Rt;
                                const cv::Mat mask0, mask1;
                                const bool ok =
                                    peer->compute(frames[i - 1].gray, frames[i - 1].depth, mask0,
                                                  frames[i].gray, frames[i].depth, mask1, Rt);
                                // dst_p = Rt * src_p (OpenCV's documentation, confirmed against the
                                // synthetic ground truth): with src = previous, Rt = T_cur_prev.
                                if (ok) T = from_cv(Rt);
                                return ok;
                              }));
    }
#ifdef MVCNET_BENCH_OPEN3D
    {
      std::vector<std::shared_ptr<open3d::geometry::RGBDImage>> images;
      for (const auto& frame : frames) images.push_back(to_open3d(frame));
      const open3d::camera::PinholeCameraIntrinsic intrinsic(
          d.camera.width, d.camera.height, d.camera.fx, d.camera.fy, d.camera.cx, d.camera.cy);
      rows.push_back(evaluate(name, "Open3D RGB-D (hybrid)", d, frames,
                              [&](int i, geometry::Pose& T, const geometry::Pose& init) {
                                // Open3D's result maps source points into the target camera: with
                                // source = current and target = previous it is T_prev_cur (checked
                                // on the synthetic sequence's true poses, as the OpenCV convention
                                // was).
                                const auto [ok, T_target_source, information] =
                                    open3d::pipelines::odometry::ComputeRGBDOdometry(
                                        *images[i], *images[i - 1], intrinsic,
                                        init.inverse().matrix());
                                (void)information;
                                if (ok) T.matrix() = T_target_source.inverse();
                                return ok;
                              }));
    }
#endif
  }
  std::printf("\n%-26s %-34s %10s %10s %9s %9s %8s\n", "sequence (640x480)", "method", "RPE mm",
              "RPE deg", "ATE mm", "ms/pair", "failed");
  for (const auto& r : rows)
    std::printf("%-26s %-34s %10.2f %10.3f %9.1f %9.1f %8d\n", r.sequence.c_str(), r.method.c_str(),
                1e3 * r.rpe_t, r.rpe_r, 1e3 * r.ate, r.ms, r.failures);
#ifndef MVCNET_BENCH_OPEN3D
  std::printf("(no Open3D row: built without libopen3d-dev)\n");
#endif
  if (!json.empty()) {
    std::ofstream f(json);
    f << "[\n";
    for (size_t i = 0; i < rows.size(); ++i)
      f << "  {\"sequence\": \"" << rows[i].sequence << "\", \"method\": \"" << rows[i].method
        << "\", \"rpe_t_m\": " << rows[i].rpe_t << ", \"rpe_r_deg\": " << rows[i].rpe_r
        << ", \"ate_m\": " << rows[i].ate << ", \"ms_per_pair\": " << rows[i].ms
        << ", \"failures\": " << rows[i].failures << "}" << (i + 1 < rows.size() ? "," : "")
        << "\n";
    f << "]\n";
  }
  fs::remove_all(synth);
  return 0;
}
