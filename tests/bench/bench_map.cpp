// mvcnet-map's integration against Open3D's own colour TSDF integration, on the same
// keyframes (a synthetic room at 320x240 with the sensor's noise, true poses): ms per
// keyframe, mesh extraction, memory and memory per m^3 of the map's bounding box.
//   ours            SemanticVolume: TSDF + 13-class 16-bit labels in one block grid, one pass
//   reference       ReferenceVolume, the first implementation: Open3D's ScalableTSDFVolume
//                   (no colour) + float32 label blocks, two passes
// and the share of the reference's mesh vertices that ours labels the same (each volume's
// labels looked up at the reference mesh's vertices).
//   Open3D legacy   ScalableTSDFVolume with RGB8 colour
//   Open3D tensor   t::geometry::VoxelBlockGrid {tsdf, weight, color} on the CPU
// Usage: mvcnet_bench_map [--threads N] [--keyframes N] [--reps N] [--json FILE]
#include <omp.h>
#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/core/EigenConverter.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <open3d/pipelines/integration/UniformTSDFVolume.h>
#include <open3d/t/geometry/Image.h>
#include <open3d/t/geometry/TriangleMesh.h>
#include <open3d/t/geometry/VoxelBlockGrid.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "mvcnet/data/synth/dataset_writer.h"
#include "mvcnet/data/synth/renderer.h"
#include "mvcnet/data/synth/trajectory.h"
#include "mvcnet/map/reference_volume.h"
#include "mvcnet/map/semantic_volume.h"

namespace {
using namespace mvcnet;
using Clock = std::chrono::steady_clock;
namespace integration = open3d::pipelines::integration;

struct Keyframe {
  cv::Mat rgb, depth;  // BGR 8-bit; metres
  std::vector<float> probabilities;
  geometry::Pose T;
};

struct Row {
  std::string name;
  std::vector<double> ms_per_keyframe, extract_ms;
  int64_t bytes = 0, vertices = 0;
  double box_m3 = 0;
};

double ms_since(Clock::time_point t0) {
  return 1e3 * std::chrono::duration<double>(Clock::now() - t0).count();
}

double cpu_ms() {  // of every thread of the process
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return 1e3 * (u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-3 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double box_volume(const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) return 0;
  Eigen::Vector3d lo = points.front(), hi = lo;
  for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).prod();
}

open3d::geometry::RGBDImage legacy_rgbd(const Keyframe& k, const map::VolumeOptions& o) {
  const cv::Mat depth = map::depth_in_range(k.depth, o);
  open3d::geometry::Image d, c;
  d.Prepare(depth.cols, depth.rows, 1, 4);
  for (int v = 0; v < depth.rows; ++v)
    std::memcpy(d.data_.data() + size_t(v) * depth.cols * 4, depth.ptr<float>(v),
                size_t(depth.cols) * 4);
  c.Prepare(depth.cols, depth.rows, 3, 1);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const auto bgr = k.rgb.at<cv::Vec3b>(v, u);
      for (int ch = 0; ch < 3; ++ch) c.data_[size_t((v * depth.cols + u) * 3 + ch)] = bgr[2 - ch];
    }
  return open3d::geometry::RGBDImage(c, d);
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, keyframes = 30, reps = 3;
  std::string json;
  bool only_ours = false;  // --only-ours 1: our integration alone (for profiling)
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--keyframes")) keyframes = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--reps")) reps = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--json")) json = argv[i + 1];
    if (!std::strcmp(argv[i], "--only-ours")) only_ours = std::atoi(argv[i + 1]) != 0;
  }
  if (threads < 1 || keyframes < 1 || reps < 1) {
    std::fprintf(stderr, "mvcnet_bench_map: --threads, --keyframes and --reps must be positive\n");
    return 2;
  }
  omp_set_num_threads(threads);
  const int W = 320, H = 240, K = 13;
  const auto scene = data::synth::generate_scene(7);
  const data::synth::RayCaster caster(scene);
  const auto camera = data::synth::synthetic_camera(W, H);
  // A keyframe every 4th frame of a 30 fps walk through the room.
  const auto poses = data::synth::make_trajectory(scene, 4 * keyframes, 30, 7);
  std::vector<Keyframe> frames;
  for (int i = 0; i < keyframes; ++i) {
    const auto f =
        data::synth::render(scene, caster, poses[size_t(4 * i)], camera, {}, uint64_t(i));
    Keyframe k{f.rgb, f.depth, std::vector<float>(size_t(K * W * H), 0.1f / (K - 1)),
               poses[size_t(4 * i)]};
    for (int p = 0; p < W * H; ++p)
      if (f.labels.data[p] >= 1) k.probabilities[size_t((f.labels.data[p] - 1) * W * H + p)] = 0.9f;
    frames.push_back(std::move(k));
  }
  // Again after rendering: a library initialised on the way may have reset it.
  omp_set_num_threads(threads);
  const map::VolumeOptions o;  // configs/map.yaml's defaults
  const open3d::camera::PinholeCameraIntrinsic intrinsic(W, H, camera.fx, camera.fy, camera.cx,
                                                         camera.cy);
  std::printf(
      "%d keyframes at %dx%d, voxel %.3f m, truncation %.3f m, %d threads (OpenMP: %d), %d timed "
      "runs after one untimed\n",
      keyframes, W, H, o.voxel_size, o.truncation, threads, omp_get_max_threads(), reps);

  std::vector<Row> rows(4);
  int64_t agreement = 0, agreement_of = 0;  // reference mesh vertices labelled alike
  rows[0].name = "ours (TSDF + 13-class labels)";
  rows[1].name = "reference (Open3D TSDF + float labels)";
  rows[2].name = "Open3D ScalableTSDFVolume, RGB8 colour";
  rows[3].name = "Open3D VoxelBlockGrid (tensor, CPU), colour";
  // One untimed run of all four first: the first map a process builds pays the page faults
  // of fresh memory (ours, run first, measured 61-83 ms per keyframe then).
  for (int rep = -1; rep < reps; ++rep) {
    const bool timed = rep >= 0;
    {  // ours
      map::SemanticVolume volume(o, K);
      const double cpu0 = cpu_ms();
      const auto t0 = Clock::now();
      for (const auto& k : frames)
        volume.integrate({k.depth, camera, k.T, k.probabilities.data(), H, W}, "bench");
      if (timed) rows[0].ms_per_keyframe.push_back(ms_since(t0) / keyframes);
      if (only_ours)
        std::printf("ours: %.2f ms of CPU per keyframe\n", (cpu_ms() - cpu0) / keyframes);
      const auto t1 = Clock::now();
      const auto mesh = volume.extract_mesh();
      if (timed) rows[0].extract_ms.push_back(ms_since(t1));
      const auto s = volume.statistics();
      rows[0].bytes = s.tsdf_bytes + s.label_bytes;
      rows[0].vertices = int64_t(mesh.positions.size());
      std::vector<Eigen::Vector3d> pts;
      for (const auto& p : mesh.positions) pts.push_back(p.cast<double>());
      rows[0].box_m3 = box_volume(pts);
    }
    if (only_ours) {
      std::printf("ours %.2f ms per keyframe\n",
                  rows[0].ms_per_keyframe.empty() ? 0.0 : rows[0].ms_per_keyframe.back());
      continue;
    }
    {  // the reference implementation, and the labels' agreement with ours
      map::ReferenceVolume volume(o, K);
      const auto t0 = Clock::now();
      for (const auto& k : frames)
        volume.integrate({k.depth, camera, k.T, k.probabilities.data(), H, W}, "bench");
      if (timed) rows[1].ms_per_keyframe.push_back(ms_since(t0) / keyframes);
      const auto t1 = Clock::now();
      const auto mesh = volume.extract_mesh();
      if (timed) rows[1].extract_ms.push_back(ms_since(t1));
      const auto s = volume.statistics();
      rows[1].bytes = s.tsdf_bytes + s.label_bytes;
      rows[1].vertices = int64_t(mesh.positions.size());
      std::vector<Eigen::Vector3d> pts;
      for (const auto& p : mesh.positions) pts.push_back(p.cast<double>());
      rows[1].box_m3 = box_volume(pts);
      if (!timed) {
        map::SemanticVolume ours(o, K);
        for (const auto& k : frames)
          ours.integrate({k.depth, camera, k.T, k.probabilities.data(), H, W}, "bench");
        auto a = mesh, b = mesh;
        volume.label_any_mesh(a, o.voxel_size);
        ours.label_any_mesh(b, o.voxel_size);
        for (size_t i = 0; i < a.labels.size(); ++i)
          if (a.labels[i] > 0) ++agreement_of, agreement += a.labels[i] == b.labels[i];
      }
    }
    for (int r = 2; r <= 2; ++r) {  // Open3D legacy, with colour
      integration::ScalableTSDFVolume volume(o.voxel_size, o.truncation,
                                             integration::TSDFVolumeColorType::RGB8);
      std::vector<open3d::geometry::RGBDImage> images;
      for (const auto& k : frames) images.push_back(legacy_rgbd(k, o));  // conversion not timed
      const auto t0 = Clock::now();
      for (size_t i = 0; i < frames.size(); ++i)
        volume.Integrate(images[i], intrinsic, frames[i].T.inverse().matrix());
      if (timed) rows[size_t(r)].ms_per_keyframe.push_back(ms_since(t0) / keyframes);
      const auto t1 = Clock::now();
      const auto mesh = volume.ExtractTriangleMesh();
      if (timed) rows[size_t(r)].extract_ms.push_back(ms_since(t1));
      rows[size_t(r)].bytes = int64_t(volume.volume_units_.size()) *
                              int64_t(16 * 16 * 16 * sizeof(open3d::geometry::TSDFVoxel) +
                                      sizeof(integration::UniformTSDFVolume));
      rows[size_t(r)].vertices = int64_t(mesh->vertices_.size());
      rows[size_t(r)].box_m3 = box_volume(mesh->vertices_);
    }
    {  // Open3D's tensor pipeline
      namespace core = open3d::core;
      namespace tg = open3d::t::geometry;
      tg::VoxelBlockGrid vbg({"tsdf", "weight", "color"},
                             {core::Float32, core::Float32, core::Float32}, {{1}, {1}, {3}},
                             float(o.voxel_size), 16, 20000, core::Device("CPU:0"));
      const core::Tensor K_t = core::eigen_converter::EigenMatrixToTensor(
          (Eigen::Matrix3d() << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1)
              .finished());
      std::vector<tg::Image> depths, colors;
      for (const auto& k : frames) {
        const cv::Mat d = map::depth_in_range(k.depth, o);
        std::vector<float> dv(d.begin<float>(), d.end<float>());
        depths.emplace_back(core::Tensor(dv, {H, W, 1}, core::Float32));
        std::vector<float> cv_(size_t(W * H * 3));  // Open3D pairs float depth with float colour
        for (int p = 0; p < W * H; ++p)
          for (int ch = 0; ch < 3; ++ch)
            cv_[size_t(p * 3 + ch)] = k.rgb.data[p * 3 + 2 - ch] / 255.0f;
        colors.emplace_back(core::Tensor(cv_, {H, W, 3}, core::Float32));
      }
      const float multiplier = float(o.truncation / o.voxel_size);
      const auto t0 = Clock::now();
      for (size_t i = 0; i < frames.size(); ++i) {
        const core::Tensor E =
            core::eigen_converter::EigenMatrixToTensor(frames[i].T.inverse().matrix());
        const auto blocks =
            vbg.GetUniqueBlockCoordinates(depths[i], K_t, E, 1.0f, float(o.depth_max), multiplier);
        vbg.Integrate(blocks, depths[i], colors[i], K_t, E, 1.0f, float(o.depth_max), multiplier);
      }
      if (timed) rows[3].ms_per_keyframe.push_back(ms_since(t0) / keyframes);
      const auto t1 = Clock::now();
      const auto mesh = vbg.ExtractTriangleMesh(1.0f).ToLegacy();
      if (timed) rows[3].extract_ms.push_back(ms_since(t1));
      rows[3].bytes = vbg.GetHashMap().Size() * 16 * 16 * 16 * (4 + 4 + 12);
      rows[3].vertices = int64_t(mesh.vertices_.size());
      rows[3].box_m3 = box_volume(mesh.vertices_);
    }
  }
  if (only_ours) return 0;
  auto range = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.1f (%.1f-%.1f)", v[v.size() / 2], v.front(), v.back());
    return std::string(buf);
  };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf("%-46s %-20s %-20s %9s %8s %10s\n", "method", "ms/keyframe", "extract ms", "vertices",
              "MB", "MB per m3");
  for (const auto& r : rows)
    std::printf("%-46s %-20s %-20s %9lld %8.1f %10.2f\n", r.name.c_str(),
                range(r.ms_per_keyframe).c_str(), range(r.extract_ms).c_str(),
                (long long)r.vertices, r.bytes / 1e6,
                r.box_m3 > 0 ? r.bytes / 1e6 / r.box_m3 : 0.0);
  const double ratio_legacy = median(rows[0].ms_per_keyframe) / median(rows[2].ms_per_keyframe);
  const double ratio_tensor = median(rows[0].ms_per_keyframe) / median(rows[3].ms_per_keyframe);
  std::printf("labels: ours equals the reference at %.2f%% of its %lld labelled vertices\n",
              100.0 * agreement / std::max<int64_t>(agreement_of, 1), (long long)agreement_of);
  std::printf(
      "ours / Open3D legacy colour: %.2fx, ours / Open3D tensor colour: %.2fx (time per "
      "keyframe)\n",
      ratio_legacy, ratio_tensor);
  if (!json.empty()) {
    std::ofstream f(json);
    f << "{\"keyframes\": " << keyframes << ", \"width\": " << W << ", \"height\": " << H
      << ", \"threads\": " << threads << ", \"rows\": [";
    for (size_t i = 0; i < rows.size(); ++i) {
      const auto& r = rows[i];
      f << (i ? ", " : "") << "{\"name\": \"" << r.name << "\", \"ms_per_keyframe\": [";
      for (size_t k = 0; k < r.ms_per_keyframe.size(); ++k)
        f << (k ? ", " : "") << r.ms_per_keyframe[k];
      f << "], \"extract_ms\": [";
      for (size_t k = 0; k < r.extract_ms.size(); ++k) f << (k ? ", " : "") << r.extract_ms[k];
      f << "], \"bytes\": " << r.bytes << ", \"vertices\": " << r.vertices
        << ", \"bounding_box_m3\": " << r.box_m3 << "}";
    }
    f << "], \"label_agreement_with_reference\": "
      << double(agreement) / double(std::max<int64_t>(agreement_of, 1))
      << ", \"ratio_to_open3d_legacy_colour\": " << ratio_legacy
      << ", \"ratio_to_open3d_tensor_colour\": " << ratio_tensor << "}\n";
  }
  return 0;
}
