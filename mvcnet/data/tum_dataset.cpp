#include "mvcnet/data/tum_dataset.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "mvcnet/config/yaml_file.h"
#include "mvcnet/io/atomic_file.h"

namespace mvcnet::data {
namespace fs = std::filesystem;

namespace {
template <typename Fn>
void for_each_line(const std::string& path, Fn&& fn, bool only_complete_lines = false) {
  if (fs::is_directory(path)) throw std::runtime_error(path + ": is a folder, not a list");
  std::ifstream file(path);
  if (!file) throw std::runtime_error(path + ": cannot open");
  std::stringstream text;
  text << file.rdbuf();
  std::string all = text.str();
  if (only_complete_lines) all.erase(all.rfind('\n') == std::string::npos ? 0 : all.rfind('\n') + 1);
  std::istringstream f(all);
  std::string line;
  int number = 0;
  while (std::getline(f, line)) {
    ++number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream s(line);
    if (!fn(s))
      throw std::runtime_error(path + ":" + std::to_string(number) + ": cannot parse '" + line +
                               "'");
  }
}

template <typename T>
const T* nearest(const std::vector<std::pair<double, T>>& sorted, double t, double max_dt) {
  auto it = std::lower_bound(sorted.begin(), sorted.end(), t,
                             [](const std::pair<double, T>& a, double v) { return a.first < v; });
  const std::pair<double, T>* best = nullptr;
  if (it != sorted.end()) best = &*it;
  if (it != sorted.begin() && (!best || t - std::prev(it)->first < best->first - t))
    best = &*std::prev(it);
  return best && std::abs(best->first - t) <= max_dt ? &best->second : nullptr;
}
// Ground truth at time t: interpolated (linear translation, slerp rotation) between the
// poses around t when both lie within max_dt of it, like the TUM benchmark tools; else
// the nearest pose within max_dt.
std::optional<geometry::Pose> interpolate_pose(
    const std::vector<std::pair<double, geometry::Pose>>& gt, double t, double max_dt) {
  auto it = std::lower_bound(
      gt.begin(), gt.end(), t,
      [](const std::pair<double, geometry::Pose>& a, double v) { return a.first < v; });
  if (it != gt.end() && it->first == t) return it->second;
  if (it == gt.begin() || it == gt.end()) {
    if (const auto* p = nearest(gt, t, max_dt)) return *p;
    return std::nullopt;
  }
  const auto& [t1, T1] = *it;
  const auto& [t0, T0] = *std::prev(it);
  if (t - t0 > max_dt || t1 - t > max_dt) {  // not bracketed closely: the nearest pose, if close
    if (const auto* p = nearest(gt, t, max_dt)) return *p;
    return std::nullopt;
  }
  const double a = (t - t0) / (t1 - t0);
  geometry::Pose T = geometry::Pose::Identity();
  T.translation() = (1 - a) * T0.translation() + a * T1.translation();
  T.linear() = Eigen::Quaterniond(T0.rotation())
                   .slerp(a, Eigen::Quaterniond(T1.rotation()))
                   .toRotationMatrix();
  return T;
}

}  // namespace

std::vector<std::pair<double, std::string>> read_tum_list(const std::string& path,
                                                          bool only_complete_lines) {
  std::vector<std::pair<double, std::string>> out;
  for_each_line(
      path,
      [&](std::istringstream& s) {
        double t;
        std::string file;
        if (!(s >> t >> file) || !std::isfinite(t)) return false;
        out.emplace_back(t, file);
        return true;
      },
      only_complete_lines);
  std::sort(out.begin(), out.end());
  // One entry per frame: a repeated timestamp (or image) would drop or double a frame.
  for (size_t i = 1; i < out.size(); ++i)
    if (out[i].first == out[i - 1].first)
      throw std::runtime_error(path + ": timestamp " + format_timestamp(out[i].first) +
                               " is listed twice (" + out[i - 1].second + ", " + out[i].second +
                               ")");
  std::map<std::string, double> seen;
  for (const auto& [t, file] : out)
    if (const auto [at, fresh] = seen.emplace(file, t); !fresh)
      throw std::runtime_error(path + ": " + file + " is listed at two timestamps (" +
                               format_timestamp(at->second) + " and " + format_timestamp(t) + ")");
  return out;
}

std::vector<std::pair<double, geometry::Pose>> read_tum_trajectory(const std::string& path) {
  std::vector<std::pair<double, geometry::Pose>> out;
  for_each_line(path, [&](std::istringstream& s) {
    double t;
    std::array<double, 7> v;
    if (!(s >> t)) return false;
    for (double& x : v)
      if (!(s >> x)) return false;
    for (double x : v)
      if (!std::isfinite(x)) return false;
    const double qn = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (std::abs(qn - 1) > 1e-2) return false;  // not a unit quaternion
    out.emplace_back(t, geometry::pose_from_tum(v));
    return true;
  });
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return out;
}

void write_tum_trajectory(const std::string& path,
                          const std::vector<std::pair<double, geometry::Pose>>& poses) {
  io::write_atomically(path, [&](const std::string& tmp) {
    std::ofstream f(tmp);
    f << "# timestamp tx ty tz qx qy qz qw (camera to world)\n"
      << std::fixed << std::setprecision(6);
    for (const auto& [t, T] : poses) {
      f << t;
      f << std::setprecision(9);
      for (double v : geometry::pose_to_tum(T)) f << " " << v;
      f << std::setprecision(6) << "\n";
    }
    f.close();  // the last buffer is written here: a full disk shows only now
    if (!f) throw std::runtime_error(path + ": cannot write (disk full or not writable?)");
  });
}

geometry::Pinhole tum_intrinsics(const std::string& name, std::string* source) {
  auto has = [&](const char* a, const char* b) {
    return name.find(a) != std::string::npos || name.find(b) != std::string::npos;
  };
  auto set = [&](const char* s, geometry::Pinhole p) {
    if (source) *source = s;
    return p;
  };
  // The TUM RGB-D benchmark's published (ROS default) intrinsics per sensor.
  if (has("freiburg1", "fr1")) return set("fr1", {517.3, 516.5, 318.6, 255.3, 640, 480});
  if (has("freiburg2", "fr2")) return set("fr2", {520.9, 521.0, 325.1, 249.7, 640, 480});
  if (has("freiburg3", "fr3")) return set("fr3", {535.4, 539.2, 320.1, 247.6, 640, 480});
  return set("default", {525.0, 525.0, 319.5, 239.5, 640, 480});
}

std::vector<std::pair<size_t, size_t>> associate(
    const std::vector<std::pair<double, std::string>>& rgb,
    const std::vector<std::pair<double, std::string>>& depth, double max_dt) {
  std::vector<size_t> order(depth.size());
  for (size_t j = 0; j < order.size(); ++j) order[j] = j;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return depth[a].first < depth[b].first; });
  struct Candidate {
    double dt;
    size_t i, j;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < rgb.size(); ++i) {
    const double t = rgb[i].first;
    auto it = std::lower_bound(order.begin(), order.end(), t - max_dt,
                               [&](size_t j, double v) { return depth[j].first < v; });
    for (; it != order.end() && depth[*it].first < t + max_dt; ++it)
      if (std::abs(depth[*it].first - t) < max_dt)
        candidates.push_back({std::abs(depth[*it].first - t), i, *it});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.dt, a.i, a.j) < std::tie(b.dt, b.i, b.j);
  });
  std::vector<uint8_t> rgb_used(rgb.size()), depth_used(depth.size());
  std::vector<std::pair<size_t, size_t>> pairs;
  for (const auto& c : candidates)
    if (!rgb_used[c.i] && !depth_used[c.j]) {
      rgb_used[c.i] = depth_used[c.j] = 1;
      pairs.emplace_back(c.i, c.j);
    }
  std::sort(pairs.begin(), pairs.end(),
            [&](const auto& a, const auto& b) { return rgb[a.first].first < rgb[b.first].first; });
  return pairs;
}

namespace {

// camera.yaml's keys: fx, fy, cx, cy, width, height and depth_scale (optional, 5000).
void read_camera_file(const fs::path& cam, TumDataset& d) {
  try {
    const auto y = config::load_yaml_file(cam);
    for (const auto& kv : y) {
      const auto k = kv.first.as<std::string>();
      if (k != "fx" && k != "fy" && k != "cx" && k != "cy" && k != "width" && k != "height" &&
          k != "depth_scale")
        throw std::runtime_error(cam.string() + ": unknown key '" + k + "'");
    }
    d.camera = {y["fx"].as<double>(), y["fy"].as<double>(),     y["cx"].as<double>(),
                y["cy"].as<double>(), y["width"].as<int64_t>(), y["height"].as<int64_t>()};
    d.depth_scale = y["depth_scale"] ? y["depth_scale"].as<double>() : 5000.0;
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(cam.string() + ": needs fx, fy, cx, cy, width, height (" + e.what() +
                             ")");
  }
  d.camera.validate(cam.string());
  if (!(d.depth_scale > 0 && std::isfinite(d.depth_scale)))
    throw std::runtime_error(cam.string() + ": depth_scale must be positive and finite, got " +
                             std::to_string(d.depth_scale));
}

}  // namespace

bool camera_assumed(const TumDataset& d) {
  return d.intrinsics_source == "fr1" || d.intrinsics_source == "fr2" ||
         d.intrinsics_source == "fr3" || d.intrinsics_source == "default";
}

TumDataset read_tum_camera(const std::string& dir, const std::string& camera_file) {
  TumDataset d;
  d.dir = dir;
  if (!fs::is_directory(dir)) throw std::runtime_error(dir + ": dataset folder does not exist");
  std::error_code ec;
  if (!camera_file.empty()) {
    if (!fs::is_regular_file(camera_file, ec))
      throw std::runtime_error(camera_file + ": camera file does not exist or is not a file");
    read_camera_file(camera_file, d);
    d.intrinsics_source = camera_file;
  } else if (const fs::path cam = fs::path(dir) / "camera.yaml";
             fs::symlink_status(cam, ec).type() != fs::file_type::not_found) {
    if (!fs::is_regular_file(cam, ec))
      throw std::runtime_error(cam.string() +
                               ": is not a readable file (a folder or a broken link): fix or "
                               "remove it (without it the intrinsics come from the name rule)");
    read_camera_file(cam, d);
    d.intrinsics_source = "camera.yaml";
  } else {
    d.camera = tum_intrinsics(fs::absolute(dir).lexically_normal().string(), &d.intrinsics_source);
  }
  return d;
}

TumDataset read_tum_dataset(const std::string& dir, double max_dt, const std::string& camera_file) {
  TumDataset d = read_tum_camera(dir, camera_file);
  const auto rgb = read_tum_list((fs::path(dir) / "rgb.txt").string());
  const auto depth = read_tum_list((fs::path(dir) / "depth.txt").string());
  std::vector<std::pair<double, geometry::Pose>> gt;
  const fs::path gt_path = fs::path(dir) / "groundtruth.txt";
  if (fs::is_regular_file(gt_path)) gt = read_tum_trajectory(gt_path.string());
  for (const auto& [i, j] : associate(rgb, depth, max_dt)) {
    TumFrame f{rgb[i].first, depth[j].first, rgb[i].second, depth[j].second, std::nullopt};
    f.T_world_cam = interpolate_pose(gt, f.rgb_time, max_dt);
    d.frames.push_back(f);
  }
  return d;
}

}  // namespace mvcnet::data
