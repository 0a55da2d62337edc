#include "mvcnet/io/ply.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"
#include "mvcnet/io/palette.h"

namespace mvcnet::io {
namespace {

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool parse_type(const std::string& name, Type& t) {
  static const std::pair<const char*, Type> kNames[] = {
      {"char", Type::kInt8},      {"int8", Type::kInt8},       {"uchar", Type::kUint8},
      {"uint8", Type::kUint8},    {"short", Type::kInt16},     {"int16", Type::kInt16},
      {"ushort", Type::kUint16},  {"uint16", Type::kUint16},   {"int", Type::kInt32},
      {"int32", Type::kInt32},    {"uint", Type::kUint32},     {"uint32", Type::kUint32},
      {"float", Type::kFloat32},  {"float32", Type::kFloat32}, {"double", Type::kFloat64},
      {"float64", Type::kFloat64}};
  for (const auto& [n, type] : kNames)
    if (name == n) return t = type, true;
  return false;
}

size_t type_size(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8:
      return 1;
    case Type::kInt16:
    case Type::kUint16:
      return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 0;
}

// Little endian, as the file says; this reads on little-endian hosts (x86, ARM).
double read_value(const char* p, Type t) {
  switch (t) {
    case Type::kInt8:
      return double(*reinterpret_cast<const int8_t*>(p));
    case Type::kUint8:
      return double(*reinterpret_cast<const uint8_t*>(p));
    case Type::kInt16: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case Type::kUint16: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case Type::kInt32: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::kUint32: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::kFloat32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::kFloat64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
  }
  return 0;
}

bool is_integer(Type t) { return t != Type::kFloat32 && t != Type::kFloat64; }

struct Property {
  std::string name;
  Type type = Type::kFloat32;
  bool list = false;
  Type count_type = Type::kUint8;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> properties;
};

template <class T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

}  // namespace

void write_ply(const std::string& path, const LabelledMesh& m) {
  const size_t n = m.positions.size();
  auto check = [&](size_t size, const char* what, bool optional) {
    if (size != n && !(optional && size == 0))
      throw std::invalid_argument(path + ": " + std::to_string(size) + " " + what + " for " +
                                  std::to_string(n) + " vertices");
  };
  check(m.normals.size(), "normals", true);
  check(m.labels.size(), "labels", false);
  check(m.confidence.size(), "confidences", true);
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k)
      if (t[k] < 0 || size_t(t[k]) >= n)
        throw std::invalid_argument(path + ": triangle index " + std::to_string(t[k]) +
                                    " out of range (" + std::to_string(n) + " vertices)");
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\ncomment mvcnet labelled map (labels: "
            "0 none, 1..13 the NYUv2 13 classes)\nelement vertex "
         << n << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (!m.normals.empty()) header << "property float nx\nproperty float ny\nproperty float nz\n";
  header << "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty int label\n";
  if (!m.confidence.empty()) header << "property float confidence\n";
  if (!m.triangles.empty())
    header << "element face " << m.triangles.size() << "\nproperty list uchar int vertex_indices\n";
  header << "end_header\n";
  std::string bytes = header.str();
  const auto& palette = nyu13_palette_rgb();
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) put(bytes, m.positions[i][k]);
    if (!m.normals.empty())
      for (int k = 0; k < 3; ++k) put(bytes, m.normals[i][k]);
    const int32_t label = m.labels[i];
    const cv::Vec3b rgb = label >= 0 && label < int32_t(palette.size()) ? palette[size_t(label)]
                                                                        : cv::Vec3b(128, 128, 128);
    for (int k = 0; k < 3; ++k) put(bytes, uint8_t(rgb[k]));
    put(bytes, label);
    if (!m.confidence.empty()) put(bytes, m.confidence[i]);
  }
  for (const auto& t : m.triangles) {
    put(bytes, uint8_t(3));
    for (int k = 0; k < 3; ++k) put(bytes, int32_t(t[k]));
  }
  write_bytes_atomically(path, bytes);
}

LabelledMesh read_ply(const std::string& path) {
  if (std::filesystem::is_directory(path))
    throw std::runtime_error(path + ": is a folder, not a file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto fail = [&](const std::string& why) -> std::runtime_error {
    return std::runtime_error(path + ": not a PLY this reader reads: " + why);
  };
  const size_t end = bytes.find("end_header\n");
  if (bytes.rfind("ply\n", 0) != 0 || end == std::string::npos)
    throw fail("no 'ply' line or no 'end_header'");
  std::istringstream header(bytes.substr(0, end));
  std::vector<Element> elements;
  std::string line;
  bool format = false;
  while (std::getline(header, line)) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "ply" || key == "comment" || key == "obj_info" || key.empty()) continue;
    if (key == "format") {
      std::string kind;
      words >> kind;
      if (kind != "binary_little_endian")
        throw fail("format " + kind + " (binary_little_endian only)");
      format = true;
    } else if (key == "element") {
      Element e;
      long long count = -1;
      words >> e.name >> count;
      if (!words || count < 0) throw fail("bad line '" + line + "'");
      e.count = uint64_t(count);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) throw fail("a property before any element");
      Property p;
      std::string type;
      words >> type;
      if (type == "list") {
        std::string count_type;
        p.list = true;
        words >> count_type >> type;
        if (!parse_type(count_type, p.count_type)) throw fail("bad line '" + line + "'");
      }
      words >> p.name;
      if (!words || !parse_type(type, p.type)) throw fail("bad line '" + line + "'");
      elements.back().properties.push_back(p);
    } else {
      throw fail("unknown header line '" + line + "'");
    }
  }
  if (!format) throw fail("no format line");

  LabelledMesh mesh;
  size_t at = end + std::strlen("end_header\n");
  auto need = [&](size_t size) {
    if (bytes.size() - at < size) throw fail("truncated (the header promises more data)");
  };
  for (const auto& e : elements) {
    if (e.name == "vertex") {
      int x = -1, y = -1, z = -1, nx = -1, ny = -1, nz = -1, label = -1, conf = -1;
      size_t stride = 0;
      std::vector<size_t> offset;
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const auto& p = e.properties[k];
        if (p.list) throw fail("list property '" + p.name + "' in vertex");
        offset.push_back(stride);
        stride += type_size(p.type);
        const int i = int(k);
        if (p.name == "x") x = i;
        if (p.name == "y") y = i;
        if (p.name == "z") z = i;
        if (p.name == "nx") nx = i;
        if (p.name == "ny") ny = i;
        if (p.name == "nz") nz = i;
        if (p.name == "label") label = i;
        if (p.name == "confidence") conf = i;
      }
      if (x < 0 || y < 0 || z < 0) throw fail("vertex without x, y, z");
      if (label >= 0 && !is_integer(e.properties[size_t(label)].type))
        throw fail("property 'label' is not of an integer type");
      if (e.count > (bytes.size() - at) / std::max<size_t>(stride, 1))
        throw fail("truncated (the header promises more data)");
      const bool normals = nx >= 0 && ny >= 0 && nz >= 0;
      auto value = [&](size_t row, int k) {
        return read_value(bytes.data() + row + offset[size_t(k)], e.properties[size_t(k)].type);
      };
      for (uint64_t v = 0; v < e.count; ++v, at += stride) {
        mesh.positions.emplace_back(float(value(at, x)), float(value(at, y)), float(value(at, z)));
        if (!mesh.positions.back().allFinite())
          throw fail("vertex " + std::to_string(v) + " has a non-finite position");
        if (normals)
          mesh.normals.emplace_back(float(value(at, nx)), float(value(at, ny)),
                                    float(value(at, nz)));
        mesh.labels.push_back(label >= 0 ? int32_t(value(at, label)) : 0);
        if (conf >= 0) mesh.confidence.push_back(float(value(at, conf)));
      }
    } else if (e.name == "face") {
      for (uint64_t face = 0; face < e.count; ++face) {
        for (const auto& p : e.properties) {
          if (!p.list) {
            need(type_size(p.type));
            at += type_size(p.type);
            continue;
          }
          if (!is_integer(p.count_type) || !is_integer(p.type))
            throw fail("list property '" + p.name + "' is not of integer types");
          need(type_size(p.count_type));
          const double count = read_value(bytes.data() + at, p.count_type);
          at += type_size(p.count_type);
          if (count < 0) throw fail("face " + std::to_string(face) + " has a negative count");
          if (p.name != "vertex_indices" && p.name != "vertex_index") {
            need(size_t(count) * type_size(p.type));
            at += size_t(count) * type_size(p.type);
            continue;
          }
          if (count != 3) throw fail("face " + std::to_string(face) + " is not a triangle");
          need(3 * type_size(p.type));
          Eigen::Vector3i t;
          for (int k = 0; k < 3; ++k, at += type_size(p.type)) {
            const double index = read_value(bytes.data() + at, p.type);
            if (!(index >= 0 && index < double(mesh.positions.size())))
              throw fail("face " + std::to_string(face) + " names vertex " +
                         std::to_string(int64_t(index)) + " of " +
                         std::to_string(mesh.positions.size()));
            t[k] = int(index);
          }
          mesh.triangles.push_back(t);
        }
      }
    } else {
      for (const auto& p : e.properties)
        if (p.list) throw fail("list property in element '" + e.name + "'");
      size_t stride = 0;
      for (const auto& p : e.properties) stride += type_size(p.type);
      if (e.count > (bytes.size() - at) / std::max<size_t>(stride, 1))
        throw fail("truncated (the header promises more data)");
      at += e.count * stride;
    }
  }
  return mesh;
}

}  // namespace mvcnet::io
