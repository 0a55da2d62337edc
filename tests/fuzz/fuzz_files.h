// What the fuzz targets share: a private scratch folder, and an input split into the
// several files a parser reads (parts separated by a line "@@", so the seed corpus stays
// readable text). Every target calls its parsers and accepts the errors they document
// (std::exception with a message); anything else (a crash, a sanitizer report, another
// exception, a wrong round trip) is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace mvcnet::fuzz {

inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("mvcnet_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::vector<std::string> parts_of(const uint8_t* data, size_t size, size_t at_most) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  size_t begin = 0;
  while (parts.size() + 1 < at_most) {
    const size_t sep = all.find("\n@@\n", begin);
    if (sep == std::string::npos) break;
    parts.push_back(all.substr(begin, sep - begin));
    begin = sep + 4;
  }
  parts.push_back(all.substr(begin));
  parts.resize(at_most);
  return parts;
}

inline std::string write_file(const std::string& name, const std::string& bytes) {
  const auto path = scratch() / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << bytes;
  return path.string();
}

// A finding that is not a crash (a round trip that disagrees, say): report and stop.
[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "FINDING: %s\n", what.c_str());
  std::abort();
}

}  // namespace mvcnet::fuzz
