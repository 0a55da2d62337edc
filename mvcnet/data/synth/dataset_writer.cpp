#include "mvcnet/data/synth/dataset_writer.h"

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "mvcnet/data/synth/random.h"
#include "mvcnet/data/synth/scene_mesh.h"
#include "mvcnet/data/synth/trajectory.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/palette.h"
#include "mvcnet/io/progress.h"
#include "mvcnet/io/sequence_file.h"

namespace mvcnet::data::synth {
namespace fs = std::filesystem;
namespace {

constexpr double kDepthScale = 5000;  // TUM: metres = value / 5000

double exposure_at(double t, uint64_t seed) {
  const double phase = hash_uniform(seed) * 6.283;
  return 1.0 + 0.06 * std::sin(0.7 * t + phase) + 0.03 * std::sin(2.3 * t + 2 * phase);
}

}  // namespace

geometry::Pinhole synthetic_camera(int width, int height) {
  const double f = 0.82 * width;  // 525 px at 640 x 480
  return {f, f, (width - 1) / 2.0, (height - 1) / 2.0, width, height};
}

DatasetSummary write_dataset(const DatasetOptions& o) {
  if (o.scenes < 1 || o.frames < 1 || o.width < 8 || o.height < 8 || o.keyframe_every < 1 ||
      o.radius < 0)
    throw std::invalid_argument(
        "mvcnet-synth: scenes and frames must be >= 1, the image at least 8x8, "
        "keyframe_every >= 1 and radius >= 0");
  if (!std::isfinite(o.sensor.rgb_noise) || o.sensor.rgb_noise < 0)
    throw std::invalid_argument("mvcnet-synth: --rgb-noise must be a finite level >= 0, got " +
                                std::to_string(o.sensor.rgb_noise));
  if (!(o.test_fraction >= 0) || !(o.val_fraction >= 0) || !(o.test_fraction + o.val_fraction < 1))
    throw std::invalid_argument(
        "mvcnet-synth: test_fraction and val_fraction must be >= 0 and leave training scenes "
        "(their sum below 1)");
  if (o.dense_mesh != "test" && o.dense_mesh != "all" && o.dense_mesh != "none")
    throw std::invalid_argument("mvcnet-synth: --dense-mesh must be test, all or none, got '" +
                                o.dense_mesh + "'");
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(o.out);
  const auto camera = synthetic_camera(o.width, o.height);
  DatasetSummary summary;
  // At least one test scene when asked for any (and there are two scenes); none for 0.
  const int test_scenes = o.scenes > 1 && o.test_fraction > 0
                              ? std::max(1, int(std::lround(o.scenes * o.test_fraction)))
                              : 0;
  const int val_scenes =
      o.val_fraction > 0 ? std::max(1, int(std::lround(o.scenes * o.val_fraction))) : 0;
  if (o.scenes - test_scenes - val_scenes < 1)
    throw std::invalid_argument("mvcnet-synth: " + std::to_string(o.scenes) +
                                " scenes leave none " + "for training after " +
                                std::to_string(test_scenes) + " test and " +
                                std::to_string(val_scenes) + " validation scenes");
  // The keyframes of every scene: K/2, K/2 + K, ... (mvcnet-track's --keyframe-every rule).
  std::vector<bool> is_keyframe(size_t(o.frames), false);
  for (int k = o.keyframe_every / 2; k < o.frames; k += o.keyframe_every)
    is_keyframe[size_t(k)] = true;
  io::Progress progress("mvcnet-synth", int64_t(o.scenes) * o.frames, "frames", o.progress);
  for (int s = 0; s < o.scenes; ++s) {
    const uint64_t scene_seed = mix64(o.seed * 1000003ULL + uint64_t(s));
    char name[32];
    std::snprintf(name, sizeof name, "scene_%03d", s);
    const fs::path dir = fs::path(o.out) / name;
    for (const char* sub : {"rgb", "depth", "label", "sequences"})
      fs::create_directories(dir / sub);
    (s >= o.scenes - test_scenes                ? summary.test
     : s >= o.scenes - test_scenes - val_scenes ? summary.val
                                                : summary.train)
        .push_back(name);

    const Scene scene = generate_scene(scene_seed);
    const io::LabelledMesh mesh = scene_mesh(scene);
    io::write_ply((dir / "mesh.ply").string(), mesh);
    // The true mesh the ScanNet benchmark's rules score (mvcnet-map --evaluate): the same
    // surfaces, vertices every kDenseMeshSpacing, where a frame scans them; from mesh.ply's
    // own float corners, without a random draw (the world's other files stay as they were,
    // byte for byte).
    const bool dense =
        o.dense_mesh == "all" || (o.dense_mesh == "test" && s >= o.scenes - test_scenes);
    io::LabelledMesh dense_mesh;
    std::vector<uint8_t> scanned;
    if (dense) {
      dense_mesh = subdivide_mesh(mesh, kDenseMeshSpacing);
      scanned.assign(dense_mesh.positions.size(), 0);
    }
    const RayCaster caster(scene);
    const auto poses = make_trajectory(scene, o.frames, o.fps, scene_seed);
    std::ostringstream rgb_txt, depth_txt, assoc_txt, gt_txt, keyframes_txt;
    const std::string header =
        std::string("# mvcnet-synth ") + name + " (seed " + std::to_string(o.seed) + ")\n";
    rgb_txt << header << "# timestamp filename\n";
    depth_txt << header << "# timestamp filename\n";
    assoc_txt << header << "# rgb_timestamp rgb_file depth_timestamp depth_file\n";
    gt_txt << header << "# timestamp tx ty tz qx qy qz qw (camera to world)\n";
    keyframes_txt << header << "# timestamp of each labelled keyframe\n";
    std::vector<double> times;
    for (int i = 0; i < o.frames; ++i) {
      const double t = 1000.0 * (s + 1) + i / o.fps;
      times.push_back(t);
      SensorOptions sensor = o.sensor;
      sensor.exposure *= exposure_at(i / o.fps, scene_seed);
      const auto frame =
          render(scene, caster, poses[i], camera, sensor, scene_seed ^ mix64(uint64_t(i) + 17));
      if (dense)
        mark_scanned(dense_mesh, frame.depth_true, poses[i], camera, sensor.max_range, scanned);
      const std::string ts = data::format_timestamp(t);
      io::write_png((dir / "rgb" / (ts + ".png")).string(), frame.rgb);
      io::write_depth_png((dir / "depth" / (ts + ".png")).string(), frame.depth, kDepthScale);
      if (!o.sparse_labels || is_keyframe[size_t(i)])
        io::write_png((dir / "label" / (ts + ".png")).string(), frame.labels);
      if (is_keyframe[size_t(i)]) keyframes_txt << ts << "\n";
      rgb_txt << ts << " rgb/" << ts << ".png\n";
      depth_txt << ts << " depth/" << ts << ".png\n";
      assoc_txt << ts << " rgb/" << ts << ".png " << ts << " depth/" << ts << ".png\n";
      const auto q = geometry::pose_to_tum(poses[i]);
      gt_txt << ts;
      for (double v : q) gt_txt << " " << std::fixed << std::setprecision(6) << v;
      gt_txt << "\n";
      ++summary.frames;
      progress.advance(1, name);
    }
    if (dense)  // the surface the frames scanned (scene_mesh.h)
      io::write_ply((dir / "mesh_dense.ply").string(), scanned_part(dense_mesh, scanned));
    io::write_text_atomically((dir / "rgb.txt").string(), rgb_txt.str());
    io::write_text_atomically((dir / "depth.txt").string(), depth_txt.str());
    io::write_text_atomically((dir / "associations.txt").string(), assoc_txt.str());
    io::write_text_atomically((dir / "groundtruth.txt").string(), gt_txt.str());
    if (o.sparse_labels)
      io::write_text_atomically((dir / "keyframes.txt").string(), keyframes_txt.str());
    std::ostringstream cam;
    cam << "# Intrinsics of every image of this scene (pinhole, no distortion)\n"
        << "fx: " << camera.fx << "\nfy: " << camera.fy << "\ncx: " << camera.cx
        << "\ncy: " << camera.cy << "\nwidth: " << camera.width << "\nheight: " << camera.height
        << "\ndepth_scale: " << kDepthScale << "\n";
    io::write_text_atomically((dir / "camera.yaml").string(), cam.str());

    // Sequence files with the true poses: T_key_frame = T_world_key^-1 T_world_frame.
    for (int k = o.keyframe_every / 2; k < o.frames; k += o.keyframe_every) {
      io::Sequence seq;
      seq.dataset = "..";
      seq.camera = camera;
      seq.depth_scale = kDepthScale;
      seq.keyframe_timestamp = times[k];
      const std::string kts = data::format_timestamp(times[k]);
      seq.keyframe_rgb = "rgb/" + kts + ".png";
      seq.keyframe_depth = "depth/" + kts + ".png";
      seq.keyframe_labels = "label/" + kts + ".png";
      seq.T_world_key = poses[k].matrix();
      const auto T_key_world = poses[k].inverse();
      for (int j = std::max(0, k - o.radius); j <= std::min(o.frames - 1, k + o.radius); ++j) {
        // A view is an unlabelled frame: with sparse labels never another keyframe.
        if (j == k || (o.sparse_labels && is_keyframe[size_t(j)])) continue;
        io::SequenceFrame f;
        f.timestamp = times[j];
        f.offset = j - k;
        const std::string ts = data::format_timestamp(times[j]);
        f.rgb = "rgb/" + ts + ".png";
        f.depth = "depth/" + ts + ".png";
        f.T_key_frame = (T_key_world * poses[j]).matrix();
        seq.frames.push_back(f);
      }
      io::write_sequence((dir / "sequences" / (kts + ".yaml")).string(), seq);
      ++summary.sequences;
    }
  }
  std::ostringstream splits;
  splits << "# mvcnet-synth splits by scene (seed " << o.seed << ")\ntrain: [";
  for (size_t i = 0; i < summary.train.size(); ++i) splits << (i ? ", " : "") << summary.train[i];
  if (!summary.val.empty()) {
    splits << "]\nval: [";
    for (size_t i = 0; i < summary.val.size(); ++i) splits << (i ? ", " : "") << summary.val[i];
  }
  splits << "]\ntest: [";
  for (size_t i = 0; i < summary.test.size(); ++i) splits << (i ? ", " : "") << summary.test[i];
  splits << "]\n";
  io::write_text_atomically((fs::path(o.out) / "splits.yaml").string(), splits.str());
  progress.finish();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

void write_preview(const DatasetOptions& o, int scene_index, int rows, const std::string& path) {
  const uint64_t scene_seed = mix64(o.seed * 1000003ULL + uint64_t(scene_index));
  const Scene scene = generate_scene(scene_seed);
  const RayCaster caster(scene);
  const auto poses = make_trajectory(scene, o.frames, o.fps, scene_seed);
  const auto camera = synthetic_camera(o.width, o.height);
  std::vector<cv::Mat> lines;
  for (int r = 0; r < rows; ++r) {
    const int i = rows > 1 ? r * (o.frames - 1) / (rows - 1) : 0;
    SensorOptions sensor = o.sensor;
    sensor.exposure *= exposure_at(i / o.fps, scene_seed);
    const auto f =
        render(scene, caster, poses[i], camera, sensor, scene_seed ^ mix64(uint64_t(i) + 17));
    cv::Mat line;
    const std::vector<cv::Mat> parts{f.rgb, io::colorize_depth(f.depth, 5.0),
                                     io::colorize_labels(f.labels)};
    cv::hconcat(parts, line);
    lines.push_back(line);
  }
  cv::Mat mosaic;
  cv::vconcat(lines, mosaic);
  io::write_png(path, mosaic);
}

}  // namespace mvcnet::data::synth
