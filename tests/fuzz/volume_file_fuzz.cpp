// mvcnet-map's map file (volume.mvcmap, read by --resume; format in
// mvcnet/map/volume_file.h). Each input is read twice: as it is (the checksum guards the
// rest) and with its checksum made to match, so the header and block checks behind it
// are reached. Reading may refuse (std::runtime_error naming the file); what it accepts
// must be consistent and write back to the same bytes.
#include <cstring>
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/map/semantic_volume.h"

namespace {

uint64_t fnv1a64(const std::string& s, size_t n) {
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ uint8_t(s[i])) * 1099511628211ull;
  return h;
}

void read_back(const std::string& bytes, const char* name) {
  using namespace mvcnet;
  const std::string path = fuzz::write_file(std::string("volume_file/") + name, bytes);
  try {
    std::vector<std::string> classes, views;
    const auto volume = map::SemanticVolume::load(path, &classes, &views);
    if (int(classes.size()) != volume->classes()) fuzz::finding("class names and classes differ");
    const auto s = volume->statistics();
    if (s.label_blocks != s.tsdf_units || s.label_voxels > s.tsdf_voxels)
      fuzz::finding("inconsistent statistics");
    const std::string again = (fuzz::scratch() / "volume_file/again.mvcmap").string();
    volume->save(again, classes, views);
    std::ifstream f(again, std::ios::binary);
    const std::string written{std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
    if (written != bytes) fuzz::finding("a map file read and written back differs");
  } catch (const std::runtime_error&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  read_back(bytes, "as_is.mvcmap");
  if (bytes.size() >= 8) {
    const uint64_t h = fnv1a64(bytes, bytes.size() - 8);
    std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
    read_back(bytes, "checksummed.mvcmap");
  }
  return 0;
}
