#include "mvcnet/data/nyu/prepare.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "mvcnet/data/nyu/nyu_labeled.h"
#include "mvcnet/data/nyu/nyu_raw.h"
#include "mvcnet/data/tum_dataset.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/io/progress.h"

namespace mvcnet::data::nyu {
namespace fs = std::filesystem;
namespace {

constexpr double kDepthScale = 5000;
// A tenth of the official training scenes validate (our choice: the paper trains to
// convergence on all of trainval and names no validation set).
constexpr size_t kValEvery = 10;

struct SceneLists {
  std::map<double, std::string> frames;  // timestamp -> "rgb/x.png depth/x.png"
  std::vector<std::string> keyframes;
  std::set<double> keyframe_times;
};

}  // namespace

PrepareSummary prepare_nyu(const PrepareOptions& o) {
  LabeledFile labeled(o.labeled);
  if (!fs::is_directory(o.raw)) throw std::runtime_error(o.raw + ": raw folder does not exist");
  fs::create_directories(o.out);
  const std::set<int> test(test_indices().begin(), test_indices().end());
  const int64_t n = o.limit >= 0 ? std::min<int64_t>(o.limit, labeled.size()) : labeled.size();
  const Calibration calib;
  PrepareSummary summary;
  std::map<std::string, SceneLists> scenes;
  std::map<std::string, std::vector<RawFrame>> raw_cache;
  io::Progress progress("mvcnet-prepare-nyu", n, "keyframes", o.progress);
  for (int64_t i = 0; i < n; ++i) {
    const LabeledFrame f = labeled.frame(i);
    const fs::path scene_dir = fs::path(o.out) / f.scene;
    for (const char* sub : {"rgb", "depth", "label"}) fs::create_directories(scene_dir / sub);
    auto& lists = scenes[f.scene];
    const std::string raw_name = fs::path(f.raw_rgb).filename().string();
    const double t_key = raw_timestamp(raw_name);
    const std::string kts = data::format_timestamp(t_key);
    // Two labelled frames of one raw timestamp would write one set of files.
    if (!lists.keyframe_times.insert(t_key).second)
      throw std::runtime_error(o.labeled + ": labelled frames of scene " + f.scene +
                               " share the raw timestamp " + kts + " (frame " + std::to_string(i) +
                               " and an earlier one): their files would overwrite each other");
    io::write_png((scene_dir / "rgb" / (kts + ".png")).string(), f.rgb);
    io::write_depth_png((scene_dir / "depth" / (kts + ".png")).string(),
                        f.depth_with_holes.empty() ? f.depth : f.depth_with_holes, kDepthScale);
    io::write_png((scene_dir / "label" / (kts + ".png")).string(),
                  remap_labels(f.labels, o.classes));
    lists.frames[t_key] = "rgb/" + kts + ".png depth/" + kts + ".png";
    lists.keyframes.push_back(kts + " " + std::to_string(i) + " " +
                              (test.count(int(i)) ? "test" : "train"));
    ++summary.keyframes;

    // The raw frames around it, converted and registered into the colour camera.
    const fs::path raw_scene = fs::path(o.raw) / f.scene;
    if (!raw_cache.count(f.scene)) {
      if (fs::is_directory(raw_scene)) {
        raw_cache[f.scene] = list_raw_frames(raw_scene.string());
      } else {
        raw_cache[f.scene] = {};
        ++summary.missing_raw_scenes;
        spdlog::warn("{}: raw scene folder missing; its keyframes get no neighbours",
                     raw_scene.string());
      }
    }
    const auto& raw = raw_cache[f.scene];
    const auto at =
        std::find_if(raw.begin(), raw.end(), [&](const RawFrame& r) { return r.rgb == raw_name; });
    if (at != raw.end()) {
      const int64_t k = at - raw.begin();
      for (int64_t j = std::max<int64_t>(0, k - o.radius);
           j <= std::min<int64_t>(int64_t(raw.size()) - 1, k + o.radius); ++j) {
        if (j == k || lists.frames.count(raw[j].time)) continue;
        const std::string ts = data::format_timestamp(raw[j].time);
        const cv::Mat rgb = io::read_color((raw_scene / raw[j].rgb).string());
        const cv::Mat depth = register_depth_to_rgb(
            raw_depth_to_metres(read_raw_depth((raw_scene / raw[j].depth).string()), calib), calib);
        io::write_png((scene_dir / "rgb" / (ts + ".png")).string(), rgb);
        io::write_depth_png((scene_dir / "depth" / (ts + ".png")).string(), depth, kDepthScale);
        lists.frames[raw[j].time] = "rgb/" + ts + ".png depth/" + ts + ".png";
        ++summary.raw_frames;
      }
    } else if (!raw.empty()) {
      spdlog::warn("{}: {} not found; keyframe {} gets no neighbours", raw_scene.string(), raw_name,
                   i);
    }
    progress.advance(1, f.scene);
  }
  progress.finish();
  std::vector<std::string> train_scenes, test_scenes;
  for (const auto& [name, lists] : scenes) {
    const fs::path d = fs::path(o.out) / name;
    std::ostringstream rgb, depth, assoc, cam, keys;
    rgb << "# timestamp filename\n";
    depth << "# timestamp filename\n";
    assoc << "# rgb_timestamp rgb_file depth_timestamp depth_file\n";
    for (const auto& [t, files] : lists.frames) {
      const std::string ts = data::format_timestamp(t), r = files.substr(0, files.find(' ')),
                        dp = files.substr(files.find(' ') + 1);
      rgb << ts << " " << r << "\n";
      depth << ts << " " << dp << "\n";
      assoc << ts << " " << r << " " << ts << " " << dp << "\n";
    }
    keys << "# timestamp labeled_index split (labelled keyframes of this scene)\n";
    bool any_test = false;
    for (const auto& k : lists.keyframes) {
      keys << k << "\n";
      any_test = any_test || k.find(" test") != std::string::npos;
    }
    (any_test ? test_scenes : train_scenes).push_back(name);
    cam << "# NYU Depth v2 colour camera (toolbox camera_params.m); depth registered into it\n"
        << "fx: " << calib.rgb.fx << "\nfy: " << calib.rgb.fy << "\ncx: " << calib.rgb.cx
        << "\ncy: " << calib.rgb.cy << "\nwidth: 640\nheight: 480\ndepth_scale: " << kDepthScale
        << "\n";
    io::write_text_atomically((d / "rgb.txt").string(), rgb.str());
    io::write_text_atomically((d / "depth.txt").string(), depth.str());
    io::write_text_atomically((d / "associations.txt").string(), assoc.str());
    io::write_text_atomically((d / "camera.yaml").string(), cam.str());
    io::write_text_atomically((d / "keyframes.txt").string(), keys.str());
  }
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  // Model selection never sees the test scenes: every kValEvery-th training scene (by
  // name) is held out of train as val, whole scenes, so no room is in both.
  std::vector<std::string> fit_scenes, val_scenes;
  for (size_t i = 0; i < train_scenes.size(); ++i)
    (i % kValEvery == kValEvery - 1 ? val_scenes : fit_scenes).push_back(train_scenes[i]);
  summary.train_scenes = int(fit_scenes.size());
  summary.val_scenes = int(val_scenes.size());
  summary.test_scenes = int(test_scenes.size());
  io::write_text_atomically(
      (fs::path(o.out) / "splits.yaml").string(),
      "# scenes by the official split of their labelled frames (a scene is test if any is);\n"
      "# val: every " +
          std::to_string(kValEvery) +
          "th official training scene by name, held out of train for model selection\n"
          "train: [" +
          join(fit_scenes) + "]\nval: [" + join(val_scenes) + "]\ntest: [" + join(test_scenes) +
          "]\n");
  return summary;
}

}  // namespace mvcnet::data::nyu
