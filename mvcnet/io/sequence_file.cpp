#include "mvcnet/io/sequence_file.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "mvcnet/config/yaml_file.h"
#include "mvcnet/geometry/se3.h"
#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/image_io.h"

namespace mvcnet::io {
namespace fs = std::filesystem;
namespace {

// YAML is UTF-8: other bytes in a string would not read back as written, and a
// control character has no place in a path or a name.
bool is_utf8_text(const std::string& s) {
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const int extra = c < 0x80           ? 0
                      : (c >> 5) == 0x6  ? 1
                      : (c >> 4) == 0xe  ? 2
                      : (c >> 3) == 0x1e ? 3
                                         : -1;
    if (extra < 0 || (extra == 0 && (c < 0x20 || c == 0x7f)) || i + size_t(extra) >= s.size())
      return false;
    for (int k = 1; k <= extra; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return false;
    i += size_t(extra) + 1;
  }
  return true;
}

struct Context {
  std::string file;
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw std::runtime_error(file + ": field '" + field + "': " + what);
  }
  void only_keys(const YAML::Node& node, const std::string& field,
                 std::set<std::string> allowed) const {
    if (!node.IsMap()) fail(field, "must be a mapping");
    for (const auto& kv : node) {
      const auto key = kv.first.as<std::string>();
      if (!allowed.count(key)) fail(field.empty() ? key : field + "." + key, "unknown key");
    }
  }
  template <typename T>
  T get(const YAML::Node& node, const std::string& key, const std::string& field) const {
    const auto child = node[key];
    const std::string name = field.empty() ? key : field + "." + key;
    if (!child) fail(name, "missing");
    T value;
    try {
      value = child.as<T>();
    } catch (const YAML::Exception&) {
      fail(name, "has the wrong type");
    }
    if constexpr (std::is_same_v<T, std::string>)
      if (!is_utf8_text(value)) fail(name, "is not UTF-8 text (or holds a control character)");
    return value;
  }
};

Eigen::Matrix4d read_pose(const YAML::Node& node, const std::string& field, const Context& c) {
  if (!node || !node.IsSequence() || node.size() != 16)
    c.fail(field, "must be a list of 16 numbers (4x4 row-major)");
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) {
    try {
      m(i / 4, i % 4) = node[i].as<double>();
    } catch (const YAML::Exception&) {
      c.fail(field, "entry " + std::to_string(i) + " is not a number");
    }
  }
  const std::string problem = geometry::rigid_transform_problem(m);
  if (!problem.empty()) c.fail(field, "is not a rigid transform: " + problem);
  return m;
}

std::string number(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

}  // namespace

std::string Sequence::path(const std::string& relative) const {
  return (fs::path(dataset_dir) / relative).string();
}

Sequence read_sequence(const std::string& path, bool check_files) {
  Context c{path};
  if (!fs::is_regular_file(path)) throw std::runtime_error(path + ": sequence file does not exist");
  YAML::Node root;
  try {
    root = config::load_yaml_file(path);
  } catch (const config::YamlError& e) {
    throw std::runtime_error(e.what());
  }
  c.only_keys(root, "", {"format", "version", "dataset", "camera", "keyframe", "frames"});
  if (c.get<std::string>(root, "format", "") != "mvcnet-sequence")
    c.fail("format", "must be 'mvcnet-sequence'");
  const int version = c.get<int>(root, "version", "");
  if (version != 1 && version != Sequence::kVersion)
    c.fail("version", "is " + std::to_string(version) + "; this build reads versions 1 and " +
                          std::to_string(Sequence::kVersion));
  Sequence s;
  s.version = version;
  s.dataset = c.get<std::string>(root, "dataset", "");
  s.dataset_dir = (fs::path(path).parent_path() / s.dataset).lexically_normal().string();
  const auto cam = root["camera"];
  if (!cam) c.fail("camera", "missing");
  c.only_keys(cam, "camera", {"fx", "fy", "cx", "cy", "width", "height", "depth_scale"});
  s.camera = {c.get<double>(cam, "fx", "camera"),     c.get<double>(cam, "fy", "camera"),
              c.get<double>(cam, "cx", "camera"),     c.get<double>(cam, "cy", "camera"),
              c.get<int64_t>(cam, "width", "camera"), c.get<int64_t>(cam, "height", "camera")};
  try {
    s.camera.validate(path + ": field 'camera'");
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  s.depth_scale = c.get<double>(cam, "depth_scale", "camera");
  if (!(s.depth_scale > 0 && std::isfinite(s.depth_scale)))
    c.fail("camera.depth_scale", "must be positive and finite");
  const auto key = root["keyframe"];
  if (!key) c.fail("keyframe", "missing");
  if (version == 1)
    c.only_keys(key, "keyframe", {"timestamp", "rgb", "depth", "labels"});
  else
    c.only_keys(key, "keyframe", {"timestamp", "rgb", "depth", "labels", "T_world_key"});
  s.keyframe_timestamp = c.get<double>(key, "timestamp", "keyframe");
  s.keyframe_rgb = c.get<std::string>(key, "rgb", "keyframe");
  s.keyframe_depth = c.get<std::string>(key, "depth", "keyframe");
  s.keyframe_labels = c.get<std::string>(key, "labels", "keyframe");
  if (version >= 2) s.T_world_key = read_pose(key["T_world_key"], "keyframe.T_world_key", c);
  const auto frames = root["frames"];
  if (!frames || !frames.IsSequence()) c.fail("frames", "must be a list (possibly empty)");
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string f = "frames[" + std::to_string(i) + "]";
    const auto node = frames[i];
    c.only_keys(node, f, {"timestamp", "offset", "rgb", "depth", "T_key_frame", "quality"});
    SequenceFrame fr;
    fr.timestamp = c.get<double>(node, "timestamp", f);
    fr.offset = c.get<int>(node, "offset", f);
    fr.rgb = c.get<std::string>(node, "rgb", f);
    fr.depth = c.get<std::string>(node, "depth", f);
    fr.T_key_frame = read_pose(node["T_key_frame"], f + ".T_key_frame", c);
    const auto q = node["quality"];
    if (!q) c.fail(f + ".quality", "missing");
    c.only_keys(q, f + ".quality", {"source", "valid_ratio", "residual", "iterations"});
    fr.quality.source = c.get<std::string>(q, "source", f + ".quality");
    if (fr.quality.source != "groundtruth" && fr.quality.source != "odometry")
      c.fail(f + ".quality.source", "must be 'groundtruth' or 'odometry'");
    fr.quality.valid_ratio = c.get<double>(q, "valid_ratio", f + ".quality");
    fr.quality.residual = c.get<double>(q, "residual", f + ".quality");
    fr.quality.iterations = c.get<int>(q, "iterations", f + ".quality");
    s.frames.push_back(fr);
  }
  // One entry per frame: a frame listed twice would be fused twice, and the keyframe is
  // not one of its own views.
  if (!std::isfinite(s.keyframe_timestamp)) c.fail("keyframe.timestamp", "must be finite");
  std::map<double, size_t> times;
  std::map<std::string, size_t> images;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    const std::string f = "frames[" + std::to_string(i) + "]";
    const auto& fr = s.frames[i];
    if (!std::isfinite(fr.timestamp)) c.fail(f + ".timestamp", "must be finite");
    if (fr.timestamp == s.keyframe_timestamp || fr.rgb == s.keyframe_rgb)
      c.fail(f, "is the keyframe itself (timestamp " + std::to_string(fr.timestamp) + ", rgb " +
                    fr.rgb + "); a keyframe is not one of its own views");
    if (const auto [at, fresh] = times.emplace(fr.timestamp, i); !fresh)
      c.fail(f + ".timestamp",
             "repeats frames[" + std::to_string(at->second) + "] (each frame is listed once)");
    if (const auto [at, fresh] = images.emplace(fr.rgb, i); !fresh)
      c.fail(f + ".rgb", "repeats frames[" + std::to_string(at->second) + "]'s image " + fr.rgb +
                             " (each frame is listed once)");
  }
  if (check_files) {
    auto exists = [&](const std::string& rel, const std::string& field) {
      if (!fs::is_regular_file(s.path(rel)))
        c.fail(field, "file " + s.path(rel) + " does not exist");
    };
    exists(s.keyframe_rgb, "keyframe.rgb");
    exists(s.keyframe_depth, "keyframe.depth");
    if (!s.keyframe_labels.empty())
      exists(s.keyframe_labels, "keyframe.labels");  // "" = unlabelled
    for (size_t i = 0; i < s.frames.size(); ++i) {
      exists(s.frames[i].rgb, "frames[" + std::to_string(i) + "].rgb");
      exists(s.frames[i].depth, "frames[" + std::to_string(i) + "].depth");
    }
  }
  return s;
}

const Eigen::Matrix4d& keyframe_world_pose(const Sequence& s, const std::string& path) {
  if (!s.T_world_key)
    throw std::runtime_error(path + ": a version " + std::to_string(s.version) +
                             " sequence file has no keyframe world pose (keyframe.T_world_key, "
                             "version 2); write it again with this build's mvcnet-track or "
                             "mvcnet-synth");
  return *s.T_world_key;
}

void write_sequence(const std::string& path, const Sequence& s) {
  if (!s.T_world_key)
    throw std::runtime_error(path + ": field 'keyframe.T_world_key' is missing (version " +
                             std::to_string(Sequence::kVersion) + " requires it); nothing written");
  const std::string key_problem = geometry::rigid_transform_problem(*s.T_world_key);
  if (!key_problem.empty())
    throw std::runtime_error(path + ": field 'keyframe.T_world_key' is not a rigid transform: " +
                             key_problem + "; nothing written");
  for (size_t i = 0; i < s.frames.size(); ++i) {
    const std::string problem = geometry::rigid_transform_problem(s.frames[i].T_key_frame);
    if (!problem.empty())
      throw std::runtime_error(path + ": field 'frames[" + std::to_string(i) +
                               "].T_key_frame' is not a rigid transform: " + problem +
                               "; nothing written");
  }
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "mvcnet-sequence";
  out << YAML::Key << "version" << YAML::Value << Sequence::kVersion;
  out << YAML::Key << "dataset" << YAML::Value << s.dataset;
  out << YAML::Key << "camera" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "fx" << YAML::Value << number(s.camera.fx) << YAML::Key << "fy" << YAML::Value
      << number(s.camera.fy);
  out << YAML::Key << "cx" << YAML::Value << number(s.camera.cx) << YAML::Key << "cy" << YAML::Value
      << number(s.camera.cy);
  out << YAML::Key << "width" << YAML::Value << s.camera.width << YAML::Key << "height"
      << YAML::Value << s.camera.height;
  out << YAML::Key << "depth_scale" << YAML::Value << number(s.depth_scale) << YAML::EndMap;
  out << YAML::Key << "keyframe" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "timestamp" << YAML::Value << number(s.keyframe_timestamp);
  out << YAML::Key << "rgb" << YAML::Value << s.keyframe_rgb << YAML::Key << "depth" << YAML::Value
      << s.keyframe_depth;
  out << YAML::Key << "labels" << YAML::Value << s.keyframe_labels;
  out << YAML::Key << "T_world_key" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < 16; ++i) out << number((*s.T_world_key)(i / 4, i % 4));
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "frames" << YAML::Value << YAML::BeginSeq;
  for (const auto& f : s.frames) {
    out << YAML::BeginMap;
    out << YAML::Key << "timestamp" << YAML::Value << number(f.timestamp);
    out << YAML::Key << "offset" << YAML::Value << f.offset;
    out << YAML::Key << "rgb" << YAML::Value << f.rgb << YAML::Key << "depth" << YAML::Value
        << f.depth;
    out << YAML::Key << "T_key_frame" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < 16; ++i) out << number(f.T_key_frame(i / 4, i % 4));
    out << YAML::EndSeq;
    out << YAML::Key << "quality" << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "source" << YAML::Value << f.quality.source;
    out << YAML::Key << "valid_ratio" << YAML::Value << number(f.quality.valid_ratio);
    out << YAML::Key << "residual" << YAML::Value << number(f.quality.residual);
    out << YAML::Key << "iterations" << YAML::Value << f.quality.iterations << YAML::EndMap;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream f(tmp);
    f << "# mvcnet sequence file: a labelled keyframe and the frames tracked to it (docs/design.md, "
         "Sequence files)\n"
      << out.c_str() << "\n";
    f.close();  // the last buffer is written here: a full disk shows only now
    if (!f) throw std::runtime_error(path + ": cannot write (disk full or not writable?)");
  });
}

void check_sequence_images(const Sequence& s) {
  const int W = int(s.camera.width), H = int(s.camera.height);
  auto check = [&](const std::string& rel, const std::string& field, int kind) {
    const std::string p = s.path(rel);
    try {
      const cv::Mat m = kind == 0   ? read_color(p)
                        : kind == 1 ? read_depth(p, s.depth_scale)
                                    : read_labels(p);
      expect_size(m, W, H, p);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error("sequence field '" + field + "': " + e.what());
    }
  };
  check(s.keyframe_rgb, "keyframe.rgb", 0);
  check(s.keyframe_depth, "keyframe.depth", 1);
  if (!s.keyframe_labels.empty()) check(s.keyframe_labels, "keyframe.labels", 2);
  for (size_t i = 0; i < s.frames.size(); ++i) {
    check(s.frames[i].rgb, "frames[" + std::to_string(i) + "].rgb", 0);
    check(s.frames[i].depth, "frames[" + std::to_string(i) + "].depth", 1);
  }
}

std::string format_timestamp(double seconds) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", seconds);
  return buf;
}

std::string keyframe_name(const std::string& path, const Sequence& s) {
  const fs::path folder = fs::absolute(path).lexically_normal().parent_path();
  const fs::path scene = folder.filename() == "sequences" ? folder.parent_path() : folder;
  return scene.filename().string() + "_" + format_timestamp(s.keyframe_timestamp);
}

std::string sequence_name(const std::string& path) {
  return keyframe_name(path, read_sequence(path, /*check_files=*/false));
}

}  // namespace mvcnet::io
