#include "mvcnet/io/npy_floats.h"

#include "mvcnet/io/atomic_file.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>

namespace mvcnet::io {

NpyFloats read_npy_floats(const std::string& path) {
  if (std::filesystem::is_directory(path))
    throw std::runtime_error(path + ": is a folder, not a file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto fail = [&](const std::string& why) {
    return std::runtime_error(path + ": not a float32 .npy file: " + why);
  };
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0) throw fail("no NumPy magic");
  const int major = uint8_t(bytes[6]);
  size_t header_len = 0, start = 0;
  if (major == 1) {
    header_len = uint8_t(bytes[8]) | size_t(uint8_t(bytes[9])) << 8;
    start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw fail("truncated header");
    for (int k = 0; k < 4; ++k) header_len |= size_t(uint8_t(bytes[size_t(8 + k)])) << (8 * k);
    start = 12;
  } else {
    throw fail("format version " + std::to_string(major));
  }
  if (bytes.size() - start < header_len) throw fail("truncated header");
  const std::string header = bytes.substr(start, header_len);
  std::smatch m;
  if (!std::regex_search(header, m, std::regex("'descr':\\s*'([^']*)'")) || m[1] != "<f4")
    throw fail("dtype is not '<f4'");
  if (!std::regex_search(header, m, std::regex("'fortran_order':\\s*(True|False)")) ||
      m[1] != "False")
    throw fail("not C order");
  if (!std::regex_search(header, m, std::regex("'shape':\\s*\\(([^)]*)\\)")))
    throw fail("no shape");
  NpyFloats out;
  uint64_t count = 1;
  const std::string dims = m[1];
  if (dims.find('-') != std::string::npos) throw fail("negative dimension in the shape");
  const std::regex number("[0-9]+");
  std::sregex_iterator it(dims.begin(), dims.end(), number), done;
  for (; it != done; ++it) {
    if (it->str().size() > 12) throw fail("shape too large");
    const int64_t d = std::stoll(it->str());
    out.shape.push_back(d);
    if (d != 0 && count > (uint64_t(1) << 40) / uint64_t(d)) throw fail("shape too large");
    count *= uint64_t(d);
  }
  const size_t data = start + header_len;
  if ((bytes.size() - data) != count * 4)
    throw fail("the shape needs " + std::to_string(count * 4) + " bytes of data, the file has " +
               std::to_string(bytes.size() - data));
  out.values.resize(count);
  if (count) std::memcpy(out.values.data(), bytes.data() + data, count * 4);
  return out;
}

void write_npy_floats(const std::string& path, const std::vector<int64_t>& shape,
                      const std::vector<float>& values) {
  int64_t n = 1;
  std::string dims;
  for (size_t i = 0; i < shape.size(); ++i) {
    n *= shape[i];
    dims += (i ? ", " : "") + std::to_string(shape[i]);
  }
  if (shape.size() == 1) dims += ",";  // Python's one-element tuple
  if (n != int64_t(values.size()))
    throw std::invalid_argument(path + ": " + std::to_string(values.size()) +
                                " values for a shape of " + std::to_string(n));
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  // Magic, version 1.0, a little-endian uint16 length; the header padded with spaces and
  // ended by a newline so that the data starts at a multiple of 64 bytes (NEP 1).
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::string bytes("\x93NUMPY\x01\x00", 8);
  bytes += char(header.size() & 0xff);
  bytes += char((header.size() >> 8) & 0xff);
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
  write_bytes_atomically(path, bytes);
}

}  // namespace mvcnet::io
