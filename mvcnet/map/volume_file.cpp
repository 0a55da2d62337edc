#include "mvcnet/map/volume_file.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "mvcnet/io/atomic_file.h"
#include "mvcnet/map/semantic_volume_impl.h"

namespace mvcnet::map {
namespace {

constexpr char kMagic[8] = {'M', 'V', 'C', 'N', 'E', 'T', 'M', 'P'};

uint64_t fnv1a64(const char* data, size_t n) {
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ uint8_t(data[i])) * 1099511628211ull;
  return h;
}

class Writer {
 public:
  template <typename T>
  void put(const T& value) {
    bytes.append(reinterpret_cast<const char*>(&value), sizeof value);
  }
  void put_raw(const void* data, size_t n) { bytes.append(static_cast<const char*>(data), n); }
  void put_string(const std::string& s) {
    put(uint32_t(s.size()));
    bytes.append(s);
  }
  std::string bytes;
};

class Reader {
 public:
  Reader(const std::string& bytes, const std::string& path) : bytes_(bytes), path_(path) {}
  template <typename T>
  T get(const char* what) {
    T value;
    get_raw(&value, sizeof value, what);
    return value;
  }
  void get_raw(void* out, size_t n, const char* what) {
    if (n > end_ - at_)
      throw std::runtime_error(path_ + ": the map file ends inside its " + what +
                               " (truncated or not a map file)");
    std::memcpy(out, bytes_.data() + at_, n);
    at_ += n;
  }
  std::string get_string(const char* what) {
    const uint32_t n = get<uint32_t>(what);
    if (n > 4096) throw std::runtime_error(path_ + ": the map file's " + what + " is too long");
    std::string s(n, '\0');
    get_raw(s.data(), n, what);
    return s;
  }
  size_t remaining() const { return end_ - at_; }
  void set_end(size_t end) { end_ = end; }

 private:
  const std::string& bytes_;
  const std::string& path_;
  size_t at_ = 0, end_ = bytes_.size();
};

size_t block_bytes(int classes) {
  return 3 * sizeof(int32_t) + kBlockVoxels * (2 * sizeof(float) + sizeof(uint16_t)) +
         size_t(kBlockVoxels) * size_t(classes) * sizeof(int16_t);
}

}  // namespace

void SemanticVolume::save(const std::string& path, const std::vector<std::string>& class_names,
                          const std::vector<std::string>& views) const {
  if (int(class_names.size()) != K_)
    throw std::invalid_argument(path + ": " + std::to_string(class_names.size()) +
                                " class names for a map of " + std::to_string(K_) + " classes");
  Writer w;
  w.put_raw(kMagic, sizeof kMagic);
  w.put(kVolumeFileVersion);
  w.put(uint32_t(kBlock));
  w.put(uint32_t(K_));
  for (const double x : {options_.voxel_size, options_.truncation, options_.depth_min,
                         options_.depth_max, options_.probability_floor})
    w.put(x);
  w.put(uint32_t(class_names.size()));
  for (const auto& name : class_names) w.put_string(name);
  w.put(uint32_t(views.size()));
  for (const auto& name : views) w.put_string(name);
  const auto keys = impl_->sorted_keys();
  w.put(uint64_t(keys.size()));
  w.bytes.reserve(w.bytes.size() + keys.size() * block_bytes(K_) + 8);
  for (const int64_t key : keys) {
    const VoxelBlock& b = *impl_->blocks.at(key);
    for (int k = 0; k < 3; ++k) w.put(int32_t(b.index[k]));
    w.put_raw(b.tsdf, sizeof b.tsdf);
    w.put_raw(b.weight, sizeof b.weight);
    w.put_raw(b.count, sizeof b.count);
    w.put_raw(b.labels, size_t(kBlockVoxels) * size_t(K_) * sizeof(int16_t));
  }
  w.put(fnv1a64(w.bytes.data(), w.bytes.size()));
  io::write_bytes_atomically(path, w.bytes);
}

std::unique_ptr<SemanticVolume> SemanticVolume::load(const std::string& path,
                                                     std::vector<std::string>* class_names,
                                                     std::vector<std::string>* views) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot read the map file");
  std::ostringstream buffer;
  buffer << f.rdbuf();
  if (f.bad()) throw std::runtime_error(path + ": cannot read the map file");
  const std::string bytes = buffer.str();
  Reader r(bytes, path);
  char magic[8];
  r.get_raw(magic, sizeof magic, "magic number");
  if (std::memcmp(magic, kMagic, sizeof magic) != 0)
    throw std::runtime_error(path + ": not a map file (mvcnet-map's volume.mvcmap)");
  const uint32_t version = r.get<uint32_t>("format version");
  if (version != kVolumeFileVersion)
    throw std::runtime_error(path + ": map file format version " + std::to_string(version) +
                             "; this build reads version " + std::to_string(kVolumeFileVersion));
  // The checksum first: nothing below reads a corrupted byte.
  if (bytes.size() < sizeof kMagic + 4 + 8)
    throw std::runtime_error(path + ": the map file is truncated");
  uint64_t stored;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (stored != fnv1a64(bytes.data(), bytes.size() - 8))
    throw std::runtime_error(path +
                             ": the map file's checksum does not match its contents "
                             "(corrupted, truncated or extended)");
  r.set_end(bytes.size() - 8);
  const uint32_t side = r.get<uint32_t>("block side"), K = r.get<uint32_t>("class count");
  if (side != uint32_t(kBlock) || K < 1 || K > 65535)
    throw std::runtime_error(path + ": the map file's blocks (" + std::to_string(side) +
                             " voxels, " + std::to_string(K) + " classes) are not readable here");
  VolumeOptions o;
  for (double* x : {&o.voxel_size, &o.truncation, &o.depth_min, &o.depth_max, &o.probability_floor})
    *x = r.get<double>("settings");
  if (!(o.voxel_size > 0 && o.truncation >= o.voxel_size && std::isfinite(o.truncation) &&
        o.depth_min >= 0 && o.depth_max > o.depth_min && o.probability_floor > 0 &&
        o.probability_floor < 1))
    throw std::runtime_error(path + ": the map file's settings are out of range");
  const uint32_t named = r.get<uint32_t>("class count");
  if (named != K)  // checked before anything is allocated for them (a fuzzer's finding)
    throw std::runtime_error(path + ": the map file names " + std::to_string(named) +
                             " classes for " + std::to_string(K));
  std::vector<std::string> names(K);
  for (auto& name : names) name = r.get_string("class names");
  const uint32_t V = r.get<uint32_t>("view count");
  if (V > r.remaining() / 4) throw std::runtime_error(path + ": the map file's view list is cut");
  std::vector<std::string> integrated(V);
  for (auto& name : integrated) name = r.get_string("view names");
  const uint64_t B = r.get<uint64_t>("block count");
  if (B * block_bytes(int(K)) != r.remaining())
    throw std::runtime_error(path + ": the map file holds " + std::to_string(r.remaining()) +
                             " bytes of blocks where its header says " + std::to_string(B) +
                             " blocks (" + std::to_string(B * block_bytes(int(K))) + " bytes)");
  auto volume = std::make_unique<SemanticVolume>(o, int(K));
  int64_t last = INT64_MIN;
  for (uint64_t i = 0; i < B; ++i) {
    Eigen::Vector3i index;
    for (int k = 0; k < 3; ++k) index[k] = r.get<int32_t>("blocks");
    int64_t key;
    if (!Impl::key_of(index, key) || key <= last)
      throw std::runtime_error(path + ": the map file's block " + std::to_string(i) +
                               " is out of range or out of order");
    last = key;
    VoxelBlock& b = volume->impl_->open(key);
    r.get_raw(b.tsdf, sizeof b.tsdf, "blocks");
    r.get_raw(b.weight, sizeof b.weight, "blocks");
    r.get_raw(b.count, sizeof b.count, "blocks");
    r.get_raw(b.labels, size_t(kBlockVoxels) * K * sizeof(int16_t), "blocks");
  }
  if (class_names) *class_names = std::move(names);
  if (views) *views = std::move(integrated);
  return volume;
}

}  // namespace mvcnet::map
