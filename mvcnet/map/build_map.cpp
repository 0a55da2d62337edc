#include "mvcnet/map/build_map.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>

#include "mvcnet/data/splits.h"
#include "mvcnet/data/synth/scene.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/eval/class_names.h"
#include "mvcnet/eval/evaluate_predictions.h"
#include "mvcnet/eval/evaluation_report.h"
#include "mvcnet/eval/vertex_labels.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/json.h"
#include "mvcnet/io/npy_floats.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/provenance.h"
#include "mvcnet/io/sequence_file.h"
#include "mvcnet/map/map_scores.h"
#include "mvcnet/map/memory_estimate.h"
#include "mvcnet/map/render_map.h"
#include "mvcnet/map/semantic_volume.h"

namespace mvcnet::map {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Keyframe {
  std::string file, name;
  io::Sequence sequence;
};

using SceneKeyframes = std::map<std::string, std::vector<Keyframe>>;

// The sequences by scene (the dataset folder their images are in).
SceneKeyframes collect_scenes(const BuildMapOptions& o) {
  const auto files = data::split_sequence_files(o.sequences, o.split);
  if (files.empty())
    throw std::runtime_error(o.split.empty() ? "--sequences: no sequence files found"
                                             : "--sequences: no sequence files of --split " +
                                                   o.split + " found");
  // Scenes by their dataset folder (its full path: two worlds may both have a scene_000),
  // named by the folder's name.
  SceneKeyframes by_scene;
  std::map<std::string, std::string> folder_of, file_of;
  for (const auto& f : files) {
    auto sequence = io::read_sequence(f);
    Keyframe k{f, io::keyframe_name(f, sequence), std::move(sequence)};
    if (const auto [at, fresh] = file_of.emplace(k.name, f); !fresh)
      throw std::runtime_error("--sequences: " + f + " and " + at->second +
                               " both hold keyframe '" + k.name +
                               "': each keyframe is integrated once; remove the copy");
    std::error_code ec;
    const fs::path dir = fs::weakly_canonical(k.sequence.dataset_dir, ec);
    const std::string name = dir.filename().string();
    const auto [it, fresh] = folder_of.emplace(name, dir.string());
    if (!fresh && it->second != dir.string())
      throw std::runtime_error("--sequences: two scenes named " + name + " (" + it->second +
                               " and " + dir.string() + "), each its own world frame: map one");
    by_scene[name].push_back(std::move(k));
  }
  if (!o.scene.empty() && !by_scene.count(o.scene)) {
    std::string names;
    for (const auto& [n, _] : by_scene) names += " " + n;
    throw std::runtime_error("--scene " + o.scene + ": not among the sequences' scenes:" + names);
  }
  return by_scene;
}

// The sequences of one scene: o.scene, or the only one.
std::vector<Keyframe> scene_keyframes(const BuildMapOptions& o, std::string& scene) {
  SceneKeyframes by_scene = collect_scenes(o);
  if (!o.scene.empty()) {
    scene = o.scene;
    return std::move(by_scene[o.scene]);
  }
  if (by_scene.size() > 1) {
    std::string names;
    for (const auto& [n, _] : by_scene) names += " " + n;
    throw std::runtime_error(
        "--sequences: the sequence files come from " + std::to_string(by_scene.size()) +
        " scenes, each its own world frame (one map is one scene): name one with --scene, or "
        "map each (mvcnet-map does, into OUT/<scene>/):" +
        names);
  }
  scene = by_scene.begin()->first;
  return std::move(by_scene.begin()->second);
}

// A frame of the sequence files other than a keyframe, for its depth (map.geometry
// all_frames, evaluate.scanned): each timestamp once, from the sequence whose keyframe
// is nearest (the smallest |offset|; the first file of equals), never a keyframe itself.
struct OtherFrame {
  double timestamp = 0;
  std::string where;  // "<sequence file>: frame <timestamp>"
  DepthView view;
};

std::vector<OtherFrame> other_frames(const std::vector<Keyframe>& keys) {
  std::map<std::string, std::pair<size_t, size_t>> chosen;  // timestamp -> (key, frame)
  std::map<std::string, bool> keyframe_times;
  for (const auto& k : keys) keyframe_times[io::format_timestamp(k.sequence.keyframe_timestamp)];
  for (size_t ki = 0; ki < keys.size(); ++ki) {
    const auto& frames = keys[ki].sequence.frames;
    for (size_t fi = 0; fi < frames.size(); ++fi) {
      const std::string ts = io::format_timestamp(frames[fi].timestamp);
      if (keyframe_times.count(ts)) continue;
      const auto [it, fresh] = chosen.emplace(ts, std::pair{ki, fi});
      if (!fresh && std::abs(frames[fi].offset) <
                        std::abs(keys[it->second.first].sequence.frames[it->second.second].offset))
        it->second = {ki, fi};
    }
  }
  std::vector<OtherFrame> out;
  for (const auto& [ts, at] : chosen) {
    const auto& k = keys[at.first];
    const auto& s = k.sequence;
    const auto& f = s.frames[at.second];
    cv::Mat depth = io::read_depth(s.path(f.depth), s.depth_scale);
    io::expect_size(depth, int(s.camera.width), int(s.camera.height), s.path(f.depth));
    const Eigen::Isometry3d T(io::keyframe_world_pose(s, k.file) * f.T_key_frame);
    out.push_back({f.timestamp, k.file + ": frame " + ts, {depth, s.camera, T}});
  }
  return out;
}

std::string probability_file(const BuildMapOptions& o, const std::string& name);

// Open3D's volume holds float coordinates: 1e4 m is where their step reaches 1 mm, the
// smallest map.voxel_size.
constexpr double kMaxMapExtent = 1e4;

std::string gigabytes(int64_t bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f GB", double(bytes) / 1e9);
  return b;
}

// What integrating the keyframes (labels and depth) and `others` (depth only) will take,
// counted over all of them: exact where the depth-only frames allocate what a keyframe
// would, an upper bound where they allocate no label blocks.
MemoryEstimate estimate_memory(const std::vector<DepthView>& keyframes,
                               const std::vector<DepthView>& others, const VolumeOptions& v,
                               int classes, int64_t stop_above) {
  if (others.empty()) return estimate_map_memory(keyframes, v, classes, stop_above);
  std::vector<DepthView> all = keyframes;
  all.insert(all.end(), others.begin(), others.end());
  return estimate_map_memory(all, v, classes, stop_above);
}

// Refuses a map that would not fit in memory (map.voxel_size is a cube law), naming the
// estimate, the bound and the key, and the voxel size that would fit.
void check_memory(const std::vector<DepthView>& views, const std::vector<DepthView>& others,
                  const BuildMapOptions& o, const std::vector<Keyframe>& keys) {
  int classes = 13;  // the class count only scales the label part; the first file's if readable
  const std::string first = probability_file(o, keys.front().name);
  if (fs::is_regular_file(first)) try {
      classes = int(io::read_npy_floats(first).shape.at(0));
    } catch (const std::exception&) {
      // the integration loop reports it, naming the file
    }
  std::string bound;
  int64_t available = available_memory_bytes(&bound);
  if (o.map.max_memory_gb > 0 && o.map.max_memory_gb * 1e9 < double(available)) {
    available = int64_t(o.map.max_memory_gb * 1e9);
    bound = "map.max_memory_gb";
  }
  const auto e = estimate_memory(views, others, o.map.volume, classes, available);
  if (e.bytes <= available) {
    spdlog::info("the map will take about {} ({} blocks of 8^3 voxels); {} available",
                 gigabytes(e.bytes), e.label_blocks, gigabytes(available));
    return;
  }
  VolumeOptions larger = o.map.volume;
  while (larger.voxel_size < 1 &&
         estimate_memory(views, others, larger, classes, available).bytes > available) {
    larger.voxel_size *= 1.25;
    larger.truncation = std::max(larger.truncation, larger.voxel_size);
  }
  throw std::runtime_error(
      "map.voxel_size=" + std::to_string(o.map.volume.voxel_size) + ": the map of " +
      std::to_string(keys.size()) + " keyframes" +
      (others.empty() ? std::string() : " and " + std::to_string(others.size()) + " other frames") +
      " would take more than " + gigabytes(e.bytes) + " (counted up to the bound: " +
      std::to_string(e.label_blocks) + " blocks of 8^3 voxels), more than the " +
      gigabytes(available) + " available (" + bound + "); map.voxel_size " +
      std::to_string(larger.voxel_size) + " or larger would fit; no map was written");
}

std::string probability_file(const BuildMapOptions& o, const std::string& name) {
  const fs::path dir = fs::path(o.fused) / "probabilities";
  return ((o.map.source == "single" ? dir / "single" : dir) / (name + ".npy")).string();
}

// Class probabilities [K, H, W] of a keyframe of camera `cam`: at most 255 classes (labels
// are 8-bit), the camera's aspect ratio (the model's resolution may differ), and each
// pixel's probabilities summing to 1 (which also catches a channel-last [H, W, K] file).
void check_probabilities(const io::NpyFloats& p, const geometry::Pinhole& cam,
                         const std::string& path) {
  if (p.shape.size() != 3 || p.shape[0] < 1 || p.shape[1] < 1 || p.shape[2] < 1)
    throw std::runtime_error(path + ": expected class probabilities [K, H, W]");
  const int64_t K = p.shape[0], H = p.shape[1], W = p.shape[2];
  if (K > 255) throw std::runtime_error(path + ": " + std::to_string(K) + " classes (at most 255)");
  // Sizes agree with the camera's aspect ratio to within a pixel of rounding.
  if (std::abs(double(H) * cam.width - double(W) * cam.height) >
      double(std::max(cam.width, cam.height)))
    throw std::runtime_error(path + ": probabilities of " + std::to_string(W) + "x" +
                             std::to_string(H) + " pixels do not match the camera's " +
                             std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                             " (expected [K, H, W])");
  for (int64_t i = 0; i < H * W; ++i) {
    double sum = 0;
    for (int64_t k = 0; k < K; ++k) sum += p.values[size_t(k * H * W + i)];
    if (!(std::abs(sum - 1) < 1e-2))
      throw std::runtime_error(path + ": the class probabilities of pixel " + std::to_string(i) +
                               " sum to " + std::to_string(sum) + ", not 1 (expected [K, H, W])");
  }
}

std::vector<double> row_major(const Eigen::Matrix4d& M) {
  std::vector<double> out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out.push_back(M(r, c));
  return out;
}

io::Json volume_json(const VolumeStatistics& s, double box_m3) {
  const int64_t bytes = s.tsdf_bytes + s.label_bytes;
  return io::Json::object()
      .set("tsdf_units", s.tsdf_units)
      .set("tsdf_voxels", s.tsdf_voxels)
      .set("label_blocks", s.label_blocks)
      .set("label_voxels_observed", s.label_voxels)
      .set("tsdf_bytes", s.tsdf_bytes)
      .set("label_bytes", s.label_bytes)
      .set("bytes", bytes)
      .set("allocated_m3", s.allocated_m3)
      .set("bounding_box_m3", box_m3)
      .set("bytes_per_allocated_m3", s.allocated_m3 > 0 ? bytes / s.allocated_m3 : 0.0)
      .set("bytes_per_bounding_box_m3", box_m3 > 0 ? bytes / box_m3 : 0.0);
}

// Mesh area per class (each triangle split among its vertices' labels).
std::vector<double> class_areas(const io::LabelledMesh& m, int classes) {
  std::vector<double> area(size_t(classes), 0);
  for (const auto& t : m.triangles) {
    const Eigen::Vector3f a = m.positions[size_t(t[0])], b = m.positions[size_t(t[1])],
                          c = m.positions[size_t(t[2])];
    const double third = 0.5 * double((b - a).cross(c - a).norm()) / 3;
    for (int k = 0; k < 3; ++k) {
      const int l = m.labels[size_t(t[k])];
      if (l >= 1 && l <= classes) area[size_t(l - 1)] += third;
    }
  }
  return area;
}

// The true pose at each timestamp from the dataset's groundtruth.txt, where it has one.
std::vector<std::optional<Eigen::Isometry3d>> true_poses_at(const std::string& dir,
                                                            const std::vector<double>& times) {
  std::vector<std::optional<Eigen::Isometry3d>> out(times.size());
  if (!fs::exists(fs::path(dir) / "groundtruth.txt")) return out;
  const auto d = data::read_tum_dataset(dir);
  std::map<std::string, Eigen::Isometry3d> by_time;
  for (const auto& f : d.frames)
    if (f.T_world_cam) by_time.emplace(io::format_timestamp(f.rgb_time), *f.T_world_cam);
  for (size_t i = 0; i < times.size(); ++i) {
    const auto it = by_time.find(io::format_timestamp(times[i]));
    if (it != by_time.end()) {
      out[i] = it->second;
      continue;
    }
    for (const auto& f : d.frames)  // within 0.1 ms, as the keyframes were matched before
      if (std::abs(f.rgb_time - times[i]) < 1e-4 && f.T_world_cam) out[i] = *f.T_world_cam;
  }
  return out;
}

std::vector<std::optional<Eigen::Isometry3d>> true_keyframe_poses(
    const std::vector<Keyframe>& keys) {
  std::vector<double> times;
  for (const auto& k : keys) times.push_back(k.sequence.keyframe_timestamp);
  return true_poses_at(keys.front().sequence.dataset_dir, times);
}

// The true mesh whose vertices the ScanNet benchmark's rules score: labels 0..classes.
io::LabelledMesh read_dense_truth(const std::string& path, int classes) {
  io::LabelledMesh m = io::read_ply(path);
  if (m.positions.empty() || m.labels.size() != m.positions.size())
    throw std::runtime_error(path + ": no labelled vertices (a PLY without 'label'?)");
  for (size_t i = 0; i < m.labels.size(); ++i)
    if (m.labels[i] < 0)
      throw std::runtime_error(path + ": vertex " + std::to_string(i) + " has label " +
                               std::to_string(m.labels[i]) + " (0 = void, 1.." +
                               std::to_string(classes) + ")");
  return m;
}

std::string read_file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

io::Json benchmark_json(const VertexBenchmark& b, const std::vector<std::string>& names) {
  auto map = eval::vertex_scores_json(b.map(), names);
  map.set("labelled_vertices", b.map_labelled);
  auto vote = eval::vertex_scores_json(b.vote(), names);
  vote.set("labelled_vertices", b.vote_labelled);
  return io::Json::object()
      .set("evaluated_vertices", b.vertices - b.ignored)
      .set("map", map)
      .set("keyframe_vote", vote)
      .set("confusion_map", b.map_counts)
      .set("confusion_keyframe_vote", b.vote_counts);
}

}  // namespace

namespace {

// One scene's map into o.out.
BuildMapSummary map_scene(const BuildMapOptions& o, const std::string& scene,
                          const std::vector<Keyframe>& keys) {
  const auto t_start = Clock::now();
  BuildMapSummary summary;
  summary.scene = scene;
  summary.geometry = o.map.geometry;
  summary.keyframes = int(keys.size());
  const fs::path dense_truth = fs::path(keys.front().sequence.dataset_dir) / "mesh_dense.ply";
  const bool benchmark = o.evaluate && fs::exists(dense_truth);
  if (benchmark && !o.label_mesh.empty())
    throw std::runtime_error(
        "--label-mesh " + o.label_mesh + " and --evaluate's true mesh " + dense_truth.string() +
        " would both write vertex_labels/" + scene +
        ".txt: label another mesh without --evaluate, or score the true one without "
        "--label-mesh");
  summary.poses = "true";
  for (const auto& k : keys)
    for (const auto& f : k.sequence.frames)
      if (f.quality.source != "groundtruth") summary.poses = "tracked";
  fs::create_directories(o.out);
  spdlog::info("mapping {}: {} keyframes, {} probabilities, {} m voxels, geometry from {}",
               summary.scene, keys.size(), o.map.source, o.map.volume.voxel_size,
               o.map.geometry == "all_frames" ? "every frame" : "the keyframes");

  std::unique_ptr<SemanticVolume> volume;
  std::vector<std::string> class_names;
  std::set<std::string> resumed;        // the keyframes the --resume map holds
  std::vector<std::string> integrated;  // in order, as the map file records them
  if (!o.resume.empty()) {
    if (o.map.geometry != "keyframes")
      throw std::runtime_error(
          "--resume " + o.resume +
          ": needs map.geometry keyframes (the depth-only frames are integrated after every "
          "keyframe, so a continued all_frames map would not be the one a single run builds)");
    volume = SemanticVolume::load(o.resume, &class_names, &integrated);
    const VolumeOptions& a = volume->options();
    const VolumeOptions& b = o.map.volume;
    const std::pair<const char*, std::pair<double, double>> settings[] = {
        {"voxel_size", {a.voxel_size, b.voxel_size}},
        {"truncation", {a.truncation, b.truncation}},
        {"depth_min", {a.depth_min, b.depth_min}},
        {"depth_max", {a.depth_max, b.depth_max}},
        {"probability_floor", {a.probability_floor, b.probability_floor}}};
    for (const auto& [key, values] : settings)
      if (values.first != values.second)
        throw std::runtime_error("--resume " + o.resume + ": the map was built with map." + key +
                                 "=" + std::to_string(values.first) + ", the config gives " +
                                 std::to_string(values.second) + "; set it to the map's");
    resumed.insert(integrated.begin(), integrated.end());
    std::set<std::string> listed;
    for (const auto& k : keys) listed.insert(k.name);
    int64_t unlisted = 0;
    for (const auto& name : integrated) unlisted += !listed.count(name);
    if (unlisted > 0)
      spdlog::warn(
          "--resume {}: {} of its {} keyframes are not in these sequences (they stay "
          "in the map; the scores see only the keyframes listed)",
          o.resume, unlisted, integrated.size());
  }
  std::vector<LabelledView> views, vote_views;
  Eigen::Vector3d up_sum = Eigen::Vector3d::Zero(), eye_sum = Eigen::Vector3d::Zero();
  double integrate_seconds = 0;
  // A stopped mvcnet-fuse's folder holds some keyframes' probabilities: refused, as
  // mvcnet-eval refuses it. Its summary names the model's classes.
  const auto fused_classes = eval::check_fuse_folder(o.fused, {});
  // The keyframes' depth first: what the map will need is known before it is built.
  std::vector<DepthView> depth_views;
  for (const auto& k : keys) {
    const auto& s = k.sequence;
    cv::Mat depth = io::read_depth(s.path(s.keyframe_depth), s.depth_scale);
    io::expect_size(depth, int(s.camera.width), int(s.camera.height), s.path(s.keyframe_depth));
    const Eigen::Isometry3d T(io::keyframe_world_pose(s, k.file));
    if (!(T.translation().norm() <= kMaxMapExtent))
      throw std::runtime_error(
          k.file + ": field 'keyframe.T_world_key' puts the camera " +
          std::to_string(T.translation().norm()) + " m from the world origin; a map reaches " +
          std::to_string(int(kMaxMapExtent)) + " m (float coordinates: 1 mm steps there)");
    depth_views.push_back({depth, s.camera, T});
  }
  // The other frames' depth: integrated (all_frames) or for the scanned completeness.
  const bool all_frames = o.map.geometry == "all_frames";
  std::vector<OtherFrame> others;
  if (all_frames || (o.evaluate && o.map.evaluate.scanned)) others = other_frames(keys);
  std::vector<DepthView> other_views;
  if (all_frames)
    for (const auto& f : others) other_views.push_back(f.view);
  check_memory(depth_views, other_views, o, keys);
  io::Progress progress("mvcnet-map", int64_t(keys.size() + other_views.size()), "frames",
                        o.progress);
  for (size_t ki = 0; ki < keys.size(); ++ki) {
    const auto& k = keys[ki];
    const auto& s = k.sequence;
    const Eigen::Isometry3d T = depth_views[ki].T_world_camera;
    const std::string prob_path = probability_file(o, k.name);
    if (!fs::exists(prob_path))
      throw std::runtime_error(prob_path + ": missing (the probabilities of keyframe " + k.name +
                               " of " + k.file + "; mvcnet-fuse writes them with --probabilities)");
    if (!fs::is_regular_file(prob_path))
      throw std::runtime_error(prob_path + ": is not a file (the probabilities of keyframe " +
                               k.name + " must be an .npy file)");
    const auto probs = io::read_npy_floats(prob_path);
    check_probabilities(probs, s.camera, prob_path);
    const int K = int(probs.shape[0]);
    if (!volume) {
      volume = std::make_unique<SemanticVolume>(o.map.volume, K);
      if (!fused_classes.empty() && int(fused_classes.size()) != K)
        throw std::runtime_error(prob_path + ": " + std::to_string(K) + " classes, the model " +
                                 o.fused + "/summary.json names had " +
                                 std::to_string(fused_classes.size()));
      class_names = !fused_classes.empty() ? fused_classes
                    : K == 13              ? eval::class_names_from("nyu13")
                                           : std::vector<std::string>{};
      for (int c = int(class_names.size()); c < K; ++c)
        class_names.push_back("class " + std::to_string(c + 1));
    } else if (K != volume->classes()) {
      throw std::runtime_error(prob_path + ": " + std::to_string(K) + " classes, " +
                               (o.resume.empty() ? "the first keyframe had "
                                                 : "the --resume map " + o.resume + " has ") +
                               std::to_string(volume->classes()));
    } else if (!o.resume.empty() && ki == 0 && !fused_classes.empty() &&
               fused_classes != class_names) {
      throw std::runtime_error("--resume " + o.resume + ": its classes are not the classes " +
                               o.fused + "/summary.json names");
    }
    LabelledView view;
    view.depth = depth_views[ki].depth;
    view.camera = s.camera;
    view.T_world_camera = T;
    MapView mv{view.depth, s.camera, T, probs.values.data(), probs.shape[1], probs.shape[2]};
    const auto t0 = Clock::now();
    try {
      if (resumed.count(k.name)) {
        ++summary.resumed_keyframes;
      } else {
        volume->integrate(mv, prob_path);
        integrated.push_back(k.name);
      }
    } catch (const std::bad_alloc&) {
      throw std::runtime_error(
          "map.voxel_size=" + std::to_string(o.map.volume.voxel_size) + ": out of memory after " +
          std::to_string(ki) + " of " + std::to_string(keys.size()) +
          " keyframes (the estimate before integrating was within what was available: see "
          "docs/reliability.md for the bound); use a larger map.voxel_size");
    }
    integrate_seconds += seconds_since(t0);
    view.depth = depth_in_range(view.depth, o.map.volume);  // the scores see what was mapped
    if (benchmark) {  // the keyframe vote's labels: this keyframe's own argmax
      LabelledView vote = view;
      vote.labels = argmax_labels(probs.values.data(), probs.shape[0], probs.shape[1],
                                  probs.shape[2], int(s.camera.width), int(s.camera.height));
      vote_views.push_back(vote);
    }
    if (o.evaluate && !s.keyframe_labels.empty()) {
      view.labels = io::read_labels(s.path(s.keyframe_labels));
      io::expect_size(view.labels, int(s.camera.width), int(s.camera.height),
                      s.path(s.keyframe_labels));
    }
    views.push_back(view);
    up_sum += T.linear() * Eigen::Vector3d(0, -1, 0);  // cameras are held upright
    eye_sum += T.translation();
    progress.advance(1, k.name);
  }
  // The other frames' depth, into the TSDF alone (the label voxels are the keyframes').
  for (size_t i = 0; i < other_views.size(); ++i) {
    const auto& v = other_views[i];
    const Eigen::Isometry3d& T = v.T_world_camera;
    if (!(T.translation().norm() <= kMaxMapExtent))
      throw std::runtime_error(others[i].where +
                               ": its pose T_world_key T_key_frame puts the "
                               "camera " +
                               std::to_string(T.translation().norm()) +
                               " m from the world origin; a map reaches " +
                               std::to_string(int(kMaxMapExtent)) + " m");
    const auto t0 = Clock::now();
    try {
      volume->integrate_depth({v.depth, v.camera, T}, others[i].where);
    } catch (const std::bad_alloc&) {
      throw std::runtime_error("map.voxel_size=" + std::to_string(o.map.volume.voxel_size) +
                               ": out of memory integrating the depth of " + others[i].where +
                               "; use a larger map.voxel_size or map.geometry keyframes");
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(e.what());
    }
    integrate_seconds += seconds_since(t0);
    progress.advance(1, others[i].where);
  }
  summary.depth_frames = int(other_views.size());
  progress.finish();

  const auto t_extract = Clock::now();
  if (o.save_volume)
    volume->save((fs::path(o.out) / "volume.mvcmap").string(), class_names, integrated);
  const io::LabelledMesh mesh = volume->extract_mesh();
  const io::LabelledMesh points = volume->extract_points();
  if (!o.label_mesh.empty()) {
    io::LabelledMesh given = io::read_ply(o.label_mesh);
    const auto posterior = volume->label_any_mesh(given, o.map.label_mesh_distance);
    const fs::path dir(o.out);
    for (const char* d : {"vertex_labels", "vertex_probabilities"}) fs::create_directories(dir / d);
    eval::write_vertex_labels((dir / "vertex_labels" / (summary.scene + ".txt")).string(),
                              std::vector<int64_t>(given.labels.begin(), given.labels.end()));
    io::write_npy_floats((dir / "vertex_probabilities" / (summary.scene + ".npy")).string(),
                         {int64_t(given.positions.size()), int64_t(volume->classes())}, posterior);
    int64_t labelled = 0;
    for (const int l : given.labels) labelled += l > 0;
    spdlog::info("--label-mesh {}: {} of {} vertices labelled; {}/vertex_labels/{}.txt",
                 o.label_mesh, labelled, given.positions.size(), o.out, summary.scene);
  }
  const double extract_seconds = seconds_since(t_extract);
  if (mesh.triangles.empty())
    throw std::runtime_error("the map of " + summary.scene +
                             " is empty: no depth within [depth_min, depth_max] was integrated");
  summary.vertices = int64_t(mesh.positions.size());
  summary.triangles = int64_t(mesh.triangles.size());
  summary.ms_per_keyframe = 1e3 * integrate_seconds / double(keys.size());

  const fs::path out(o.out);
  io::write_ply((out / "map.ply").string(), mesh);
  io::write_ply((out / "points.ply").string(), points);
  const Eigen::Vector3d up = up_sum.norm() > 0 ? up_sum.normalized() : Eigen::Vector3d::UnitZ();
  io::write_png((out / "map.png").string(),
                render_map(mesh, up, eye_sum / double(keys.size()), class_names, o.map.render,
                           (out / "map.png").string()));

  Eigen::Vector3f lo = mesh.positions.front(), hi = lo;
  for (const auto& p : mesh.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double box_m3 = double((hi - lo).prod());
  const auto stats = volume->statistics();
  summary.bytes = stats.tsdf_bytes + stats.label_bytes;
  const auto voxels = volume->class_voxels();
  const auto areas = class_areas(mesh, volume->classes());
  const double voxel_m3 = std::pow(o.map.volume.voxel_size, 3);
  auto volumes = io::Json::object(), area_json = io::Json::object();
  for (int c = 0; c < volume->classes(); ++c) {
    volumes.set(class_names[size_t(c)], double(voxels[size_t(c)]) * voxel_m3);
    area_json.set(class_names[size_t(c)], areas[size_t(c)]);
  }
  int64_t unlabelled = 0;
  for (const int l : mesh.labels) unlabelled += l == 0;
  std::vector<std::string> files;
  for (const auto& k : keys) files.push_back(k.file);
  auto json =
      io::Json::object()
          .set("tool", "mvcnet-map")
          .set("provenance", io::provenance_json())
          .set("scene", summary.scene)
          .set("source", o.map.source)
          .set("geometry", o.map.geometry)
          .set("fused", o.fused)
          .set("keyframes", int64_t(keys.size()))
          .set("resumed_from", o.resume)
          .set("resumed_keyframes", int64_t(summary.resumed_keyframes))
          .set("map_file", o.save_volume ? "volume.mvcmap" : "")
          .set("depth_only_frames", int64_t(other_views.size()))
          .set("sequence_files", files)
          .set("volume", volume_json(stats, box_m3))
          .set("mesh", io::Json::object()
                           .set("vertices", summary.vertices)
                           .set("triangles", summary.triangles)
                           .set("unlabelled_vertices", unlabelled)
                           .set("bounding_box_min", std::vector<double>{lo.x(), lo.y(), lo.z()})
                           .set("bounding_box_max", std::vector<double>{hi.x(), hi.y(), hi.z()}))
          .set("points", int64_t(points.positions.size()))
          .set("up", std::vector<double>{up.x(), up.y(), up.z()})
          .set("time_s", io::Json::object()
                             .set("integration", integrate_seconds)
                             .set("ms_per_keyframe", summary.ms_per_keyframe)
                             .set("ms_per_frame", 1e3 * integrate_seconds /
                                                      double(keys.size() + other_views.size()))
                             .set("extraction", extract_seconds))
          .set("class_band_volumes_m3", volumes)
          .set("class_areas_m2", area_json);

  if (o.evaluate) {
    auto evaluation = io::Json::object();
    const auto t_eval = Clock::now();
    ViewLabelScores v;
    try {
      v = score_against_views(mesh, views, volume->classes(), o.map.evaluate);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error("--evaluate against the keyframes' labels (" + keys.front().file +
                               ", ...): " + e.what());
    }
    if (v.scored > 0) {
      summary.evaluated_views = true;
      summary.view_accuracy = v.scores.pixel_accuracy;
      summary.view_miou = v.scores.mean_iou;
      summary.view_counts = v.counts;
    }
    evaluation.set("against_views", io::Json::object()
                                        .set("vertices", v.vertices)
                                        .set("vertices_scored", v.scored)
                                        .set("scores", eval::scores_json(v.scores, class_names)));
    const fs::path truth_file = fs::path(keys.front().sequence.dataset_dir) / "mesh.ply";
    const auto truth_poses = true_keyframe_poses(keys);
    if (fs::exists(truth_file) && volume->classes() != data::synth::kNumClasses)
      throw std::runtime_error(
          "--evaluate: the map has " + std::to_string(volume->classes()) + " classes, " +
          truth_file.string() + " is labelled with mvcnet-synth's " +
          std::to_string(data::synth::kNumClasses) +
          " (nyu13): scores across different class sets mean nothing; map a 13-class model's "
          "probabilities");
    if (!fs::exists(truth_file) || !truth_poses.front()) {
      evaluation.set("against_surface", "not scored: no " + truth_file.string() +
                                            (fs::exists(truth_file) ? " true keyframe pose" : "") +
                                            " (mvcnet-synth writes mesh.ply and groundtruth.txt)");
    } else {
      // The map in the truth's frame: the first keyframe's true pose anchors it (a map
      // from tracked poses is in the tracker's frame; with true poses this is identity).
      const Eigen::Isometry3d align = *truth_poses.front() * views.front().T_world_camera.inverse();
      io::LabelledMesh aligned = mesh;
      for (auto& p : aligned.positions) p = (align * p.cast<double>()).cast<float>();
      std::vector<LabelledView> true_views;
      for (size_t i = 0; i < views.size(); ++i)
        if (truth_poses[i]) {
          LabelledView tv = views[i];
          tv.T_world_camera = *truth_poses[i];
          true_views.push_back(tv);
        }
      // evaluate.scanned: the surface every frame of the sequence files sees, at its true pose.
      std::vector<LabelledView> scanned = true_views;
      if (o.map.evaluate.scanned) {
        std::vector<double> times;
        for (const auto& f : others) times.push_back(f.timestamp);
        const auto poses = true_poses_at(keys.front().sequence.dataset_dir, times);
        for (size_t i = 0; i < others.size(); ++i)
          if (poses[i])
            scanned.push_back({depth_in_range(others[i].view.depth, o.map.volume), cv::Mat(),
                               others[i].view.camera, *poses[i]});
      }
      SurfaceScores s;
      try {
        s = score_against_surface(aligned, io::read_ply(truth_file.string()), true_views,
                                  volume->classes(), o.map.evaluate,
                                  o.map.evaluate.scanned ? &scanned : nullptr);
      } catch (const std::invalid_argument& e) {
        throw std::runtime_error(truth_file.string() + ": " + e.what());
      }
      summary.evaluated_surface = true;
      summary.mean_distance = s.mean_distance;
      summary.median_distance = s.median_distance;
      summary.completeness = s.completeness;
      summary.surface_accuracy = s.labels.pixel_accuracy;
      summary.surface_miou = s.labels.mean_iou;
      summary.surface_counts = s.label_counts;
      summary.evaluated_scanned = o.map.evaluate.scanned;
      summary.completeness_scanned = s.completeness_scanned;
      const Eigen::AngleAxisd r(align.linear());
      auto surface = io::Json::object();
      surface.set("truth", truth_file.string())
          .set("alignment", io::Json::object()
                                .set("translation_m", align.translation().norm())
                                .set("rotation_deg", r.angle() * 180 / M_PI)
                                .set("T_true_map", row_major(align.matrix())))
          .set("mean_distance_m", s.mean_distance)
          .set("median_distance_m", s.median_distance)
          .set("completeness", s.completeness)
          .set("samples_seen", s.samples_seen)
          .set("vertices_on_surface", s.vertices_on_surface)
          .set("labels", eval::scores_json(s.labels, class_names));
      if (o.map.evaluate.scanned)
        surface.set("completeness_scanned", s.completeness_scanned)
            .set("samples_scanned", s.samples_scanned)
            .set("frames_scanned", int64_t(scanned.size()));
      evaluation.set("against_surface", surface);

      // The ScanNet benchmark's rules on the true mesh's vertices, moved into the map's
      // frame: the map's labels (the --label-mesh rule) and the keyframe vote.
      if (benchmark) {
        const io::LabelledMesh truth = read_dense_truth(dense_truth.string(), volume->classes());
        io::LabelledMesh in_map;
        in_map.positions = truth.positions;
        const Eigen::Isometry3d to_map = align.inverse();
        for (auto& p : in_map.positions) p = (to_map * p.cast<double>()).cast<float>();
        in_map.labels.assign(truth.positions.size(), 0);
        volume->label_any_mesh(in_map, o.map.label_mesh_distance);
        const std::vector<int64_t> predicted(in_map.labels.begin(), in_map.labels.end());
        const auto voted = keyframe_vote_labels(in_map.positions, vote_views, volume->classes(),
                                                o.map.evaluate.depth_tolerance);
        const std::vector<int64_t> truth_labels(truth.labels.begin(), truth.labels.end());
        VertexBenchmark& b = summary.benchmark;
        b.evaluated = true;
        b.classes = volume->classes();
        b.scenes = 1;
        eval::ConfusionMatrix map_m(b.classes), vote_m(b.classes);
        eval::add_vertex_labels(map_m, predicted, truth_labels, dense_truth.string());
        eval::add_vertex_labels(vote_m, voted, truth_labels, dense_truth.string());
        b.map_counts = map_m.counts();
        b.vote_counts = vote_m.counts();
        b.vertices = int64_t(truth_labels.size());
        for (size_t i = 0; i < truth_labels.size(); ++i) {
          if (truth_labels[i] < 1 || truth_labels[i] > b.classes) {
            ++b.ignored;
            continue;
          }
          b.map_labelled += predicted[i] >= 1 && predicted[i] <= b.classes;
          b.vote_labelled += voted[i] >= 1 && voted[i] <= b.classes;
        }
        const fs::path dir(o.out);
        for (const auto& [sub, labels] : {std::pair{"vertex_labels", &predicted},
                                          {"vertex_labels_gt", &truth_labels},
                                          {"vertex_labels_vote", &voted}}) {
          fs::create_directories(dir / sub);
          eval::write_vertex_labels((dir / sub / (summary.scene + ".txt")).string(), *labels);
        }
        evaluation.set("benchmark",
                       benchmark_json(b, class_names).set("truth", dense_truth.string()));
      } else {
        evaluation.set("benchmark", "not scored: no " + dense_truth.string() +
                                        " (mvcnet-synth --dense-mesh writes it)");
      }
    }
    evaluation.set("seconds", seconds_since(t_eval));
    json.set("evaluation", evaluation);
  }
  io::write_text_atomically((out / "scores.md").string(),
                            scores_table_header() + scores_table_row(summary, o.map.source));
  if (summary.benchmark.evaluated)
    io::write_text_atomically((out / "benchmark.md").string(),
                              benchmark_table_header(class_names) +
                                  benchmark_table_rows(summary, o.map.source, class_names));
  summary.class_names = class_names;
  json.set("total_s", seconds_since(t_start));
  json.set("config", o.config_yaml);
  io::write_text_atomically((out / "summary.json").string(), json.dump(2) + "\n");
  return summary;
}

eval::VertexScores vertex_scores(const std::vector<int64_t>& counts, const VertexBenchmark& b) {
  eval::VertexScores v;
  v.scores = eval::ConfusionMatrix(b.classes, counts).scores();
  v.scenes = b.scenes;
  v.vertices = b.vertices;
  v.ignored = b.ignored;
  return v;
}

std::vector<int64_t> summed(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  if (a.size() != b.size())
    throw std::runtime_error("the scenes' maps have different class counts: scored apart");
  std::vector<int64_t> out(a);
  for (size_t i = 0; i < b.size(); ++i) out[i] += b[i];
  return out;
}

std::string percent_or_dash(bool have, double value, const char* format = "%.2f") {
  if (!have) return "-";
  char b[32];
  std::snprintf(b, sizeof b, format, 100 * value);
  return b;
}

}  // namespace

eval::VertexScores VertexBenchmark::map() const { return vertex_scores(map_counts, *this); }
eval::VertexScores VertexBenchmark::vote() const { return vertex_scores(vote_counts, *this); }

void VertexBenchmark::add(const VertexBenchmark& o) {
  if (!o.evaluated) return;
  if (evaluated && classes != o.classes)
    throw std::runtime_error("the scenes' maps have " + std::to_string(classes) + " and " +
                             std::to_string(o.classes) + " classes: scored apart");
  evaluated = true;
  classes = o.classes;
  map_counts = summed(map_counts, o.map_counts);
  vote_counts = summed(vote_counts, o.vote_counts);
  scenes += o.scenes;
  vertices += o.vertices;
  ignored += o.ignored;
  map_labelled += o.map_labelled;
  vote_labelled += o.vote_labelled;
}

BuildMapSummary build_map(const BuildMapOptions& o) {
  std::string scene;
  const auto keys = scene_keyframes(o, scene);
  return map_scene(o, scene, keys);
}

BuildMapsSummary build_maps(const BuildMapOptions& o) {
  BuildMapsSummary result;
  SceneKeyframes scenes = collect_scenes(o);
  if (!o.scene.empty() || scenes.size() == 1) {
    const std::string name = o.scene.empty() ? scenes.begin()->first : o.scene;
    result.scenes.push_back(map_scene(o, name, scenes[name]));
    result.total = result.scenes.front();
    return result;
  }
  if (!o.resume.empty())
    throw std::runtime_error("--resume " + o.resume + " continues one scene's map, the " +
                             "sequences hold " + std::to_string(scenes.size()) +
                             " scenes: name its scene with --scene");
  if (!o.label_mesh.empty())
    throw std::runtime_error("--label-mesh " + o.label_mesh + " labels one scene's mesh, the " +
                             "sequences hold " + std::to_string(scenes.size()) +
                             " scenes: name its scene with --scene");
  const auto t_start = Clock::now();
  result.several = true;
  fs::create_directories(o.out);
  spdlog::info("mapping {} scenes, each into {}/<scene>/", scenes.size(), o.out);
  for (const auto& [name, keys] : scenes) {
    BuildMapOptions one = o;
    one.out = (fs::path(o.out) / name).string();
    one.scene = name;
    result.scenes.push_back(map_scene(one, name, keys));
  }

  // Across the scenes.
  BuildMapSummary& t = result.total;
  t.scene = "all";
  t.geometry = o.map.geometry;
  t.poses = result.scenes.front().poses;
  t.class_names = result.scenes.front().class_names;
  double integration_ms = 0;
  int surfaces = 0, views = 0;
  auto json_scenes = io::Json::array();
  for (const auto& s : result.scenes) {
    if (s.class_names != t.class_names)
      throw std::runtime_error("scene " + s.scene + "'s map has other classes than scene " +
                               result.scenes.front().scene + "'s: one summary needs one class set");
    if (s.poses != t.poses) t.poses = "mixed";
    t.keyframes += s.keyframes;
    t.depth_frames += s.depth_frames;
    t.vertices += s.vertices;
    t.triangles += s.triangles;
    t.bytes = std::max(t.bytes, s.bytes);  // the largest map: they are built one at a time
    integration_ms += s.ms_per_keyframe * s.keyframes;
    if (s.evaluated_views) {
      ++views;
      t.evaluated_views = true;
      t.view_counts = summed(t.view_counts, s.view_counts);
    }
    if (s.evaluated_surface) {
      ++surfaces;
      t.evaluated_surface = true;
      t.mean_distance += s.mean_distance;
      t.median_distance += s.median_distance;
      t.completeness += s.completeness;
      t.surface_counts = summed(t.surface_counts, s.surface_counts);
      if (s.evaluated_scanned) {
        t.evaluated_scanned = true;
        t.completeness_scanned += s.completeness_scanned;
      }
    }
    t.benchmark.add(s.benchmark);
    auto js = io::Json::object()
                  .set("scene", s.scene)
                  .set("folder", (fs::path(o.out) / s.scene).string())
                  .set("poses", s.poses)
                  .set("keyframes", s.keyframes)
                  .set("depth_only_frames", s.depth_frames)
                  .set("vertices", s.vertices);
    if (s.evaluated_surface)
      js.set("mean_distance_m", s.mean_distance)
          .set("median_distance_m", s.median_distance)
          .set("completeness", s.completeness);
    if (s.evaluated_scanned) js.set("completeness_scanned", s.completeness_scanned);
    if (s.benchmark.evaluated)
      js.set("benchmark_map_mean_iou", s.benchmark.map().scores.mean_iou)
          .set("benchmark_keyframe_vote_mean_iou", s.benchmark.vote().scores.mean_iou);
    json_scenes.push(js);
  }
  const int64_t K = int64_t(t.class_names.size());
  t.ms_per_keyframe = integration_ms / std::max(1, t.keyframes);
  if (surfaces > 0) {
    t.mean_distance /= surfaces;
    t.median_distance /= surfaces;
    t.completeness /= surfaces;
    t.completeness_scanned /= surfaces;
  }
  auto json = io::Json::object()
                  .set("tool", "mvcnet-map")
                  .set("provenance", io::provenance_json())
                  .set("scenes", int64_t(result.scenes.size()))
                  .set("source", o.map.source)
                  .set("geometry", o.map.geometry)
                  .set("poses", t.poses)
                  .set("fused", o.fused)
                  .set("keyframes", int64_t(t.keyframes))
                  .set("depth_only_frames", int64_t(t.depth_frames))
                  .set("vertices", t.vertices)
                  .set("largest_map_bytes", t.bytes)
                  .set("ms_per_keyframe", t.ms_per_keyframe)
                  .set("per_scene", json_scenes);
  if (o.evaluate) {
    auto evaluation = io::Json::object();
    if (t.evaluated_views) {
      const auto sc = eval::ConfusionMatrix(K, t.view_counts).scores();
      t.view_accuracy = sc.pixel_accuracy;
      t.view_miou = sc.mean_iou;
      evaluation.set("against_views",
                     io::Json::object()
                         .set("scenes", int64_t(views))
                         .set("rule", "one confusion matrix summed over the scenes' vertices")
                         .set("scores", eval::scores_json(sc, t.class_names)));
    }
    if (t.evaluated_surface) {
      const auto sc = eval::ConfusionMatrix(K, t.surface_counts).scores();
      t.surface_accuracy = sc.pixel_accuracy;
      t.surface_miou = sc.mean_iou;
      auto surface = io::Json::object()
                         .set("scenes", int64_t(surfaces))
                         .set("rule",
                              "distances and completeness: the mean of the scenes'; labels: one "
                              "confusion matrix summed over the scenes' vertices")
                         .set("mean_distance_m", t.mean_distance)
                         .set("median_distance_m", t.median_distance)
                         .set("completeness", t.completeness)
                         .set("labels", eval::scores_json(sc, t.class_names));
      if (t.evaluated_scanned) surface.set("completeness_scanned", t.completeness_scanned);
      evaluation.set("against_surface", surface);
    }
    if (t.benchmark.evaluated) {
      // Every scene's vertex label files side by side: mvcnet-eval --vertex-pred
      // OUT/vertex_labels --vertex-gt OUT/vertex_labels_gt gives these numbers.
      const fs::path out(o.out);
      for (const char* sub : {"vertex_labels", "vertex_labels_gt", "vertex_labels_vote"}) {
        fs::create_directories(out / sub);
        for (const auto& s : result.scenes)
          if (s.benchmark.evaluated) {
            const std::string file = s.scene + ".txt";
            io::write_text_atomically((out / sub / file).string(),
                                      read_file_text((out / s.scene / sub / file).string()));
          }
      }
      evaluation.set("benchmark", benchmark_json(t.benchmark, t.class_names));
    }
    json.set("evaluation", evaluation);
  }
  std::string rows;
  for (const auto& s : result.scenes) rows += scores_table_row(s, o.map.source);
  const fs::path out(o.out);
  io::write_text_atomically((out / "scores.md").string(),
                            scores_table_header() + rows + scores_table_row(t, o.map.source));
  if (t.benchmark.evaluated)
    io::write_text_atomically((out / "benchmark.md").string(),
                              benchmark_table_header(t.class_names) +
                                  benchmark_table_rows(t, o.map.source, t.class_names));
  json.set("total_s", seconds_since(t_start));
  json.set("config", o.config_yaml);
  io::write_text_atomically((out / "summary.json").string(), json.dump(2) + "\n");
  return result;
}

std::string scores_table_header() {
  return "| scene | probabilities | poses | geometry | vertices | 3D label acc. | 3D mIoU | "
         "distance mean / median (mm) | completeness | surface label acc. | surface mIoU |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|\n";
}

std::string scores_table_row(const BuildMapSummary& s, const std::string& source) {
  char views[64] = "-", surface[200] = "- | - | - | -";
  if (s.evaluated_views)
    std::snprintf(views, sizeof views, "%.2f | %.2f", 100 * s.view_accuracy, 100 * s.view_miou);
  else
    std::snprintf(views, sizeof views, "- | -");
  if (s.evaluated_surface) {
    char scanned[48] = "";
    if (s.evaluated_scanned)
      std::snprintf(scanned, sizeof scanned, " (scanned %.1f%%)", 100 * s.completeness_scanned);
    std::snprintf(surface, sizeof surface, "%.1f / %.1f | %.1f%%%s | %.2f | %.2f",
                  1e3 * s.mean_distance, 1e3 * s.median_distance, 100 * s.completeness, scanned,
                  100 * s.surface_accuracy, 100 * s.surface_miou);
  }
  return "| " + s.scene + " | " + source + " | " + s.poses + " | " + s.geometry + " | " +
         std::to_string(s.vertices) + " | " + views + " | " + surface + " |\n";
}

std::string benchmark_table_header(const std::vector<std::string>& names) {
  std::string head =
                  "| scenes | probabilities | poses | geometry | labels | true vertices | "
                  "labelled | mIoU |",
              rule = "|---|---|---|---|---|---|---|---|";
  for (const auto& n : names) head += " " + n + " |", rule += "---|";
  return head + "\n" + rule + "\n";
}

std::string benchmark_table_rows(const BuildMapSummary& s, const std::string& source,
                                 const std::vector<std::string>& names) {
  const VertexBenchmark& b = s.benchmark;
  if (!b.evaluated) return "";
  const int64_t evaluated = b.vertices - b.ignored;
  std::string out;
  for (const bool vote : {false, true}) {
    const auto v = vote ? b.vote() : b.map();
    const int64_t labelled = vote ? b.vote_labelled : b.map_labelled;
    std::string row =
        "| " + (s.scene == "all" ? std::to_string(b.scenes) : s.scene) + " | " + source + " | " +
        s.poses + " | " + s.geometry + " | " + (vote ? "keyframe vote" : "map") + " | " +
        std::to_string(evaluated) + " | " +
        percent_or_dash(evaluated > 0, double(labelled) / std::max<int64_t>(1, evaluated),
                        "%.1f%%") +
        " | " + percent_or_dash(true, v.scores.mean_iou) + " |";
    for (size_t c = 0; c < names.size(); ++c) {
      const bool have = c < v.scores.ious.size() && v.scores.ious[c].has_value();
      row += " " + percent_or_dash(have, have ? *v.scores.ious[c] : 0) + " |";
    }
    out += row + "\n";
  }
  return out;
}

}  // namespace mvcnet::map
