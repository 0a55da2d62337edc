#include "mvcnet/io/npy.h"

#include <cstring>
#include <fstream>
#include <regex>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"

namespace mvcnet::io {

void write_npy(const std::string& path, const torch::Tensor& tensor) {
  const auto t = tensor.detach().to(torch::kCPU, torch::kFloat).contiguous();
  std::string shape = "(";
  for (int64_t d = 0; d < t.dim(); ++d) shape += std::to_string(t.size(d)) + ", ";
  if (t.dim() > 1)
    shape.resize(shape.size() - 1), shape.back() = ')';
  else
    shape += ")";
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  // magic (6) + version (2) + length (2) + header, padded to a multiple of 64 with '\n' last.
  const size_t total = (10 + header.size() + 1 + 63) / 64 * 64;
  header.append(total - 10 - header.size() - 1, ' ');
  header += '\n';
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    const uint16_t len = uint16_t(header.size());
    f.write("\x93NUMPY\x01\x00", 8);
    f.put(char(len & 0xff));
    f.put(char(len >> 8));
    f << header;
    f.write(reinterpret_cast<const char*>(t.data_ptr<float>()), std::streamsize(t.numel() * 4));
    f.close();  // the last buffer is written here: a full disk shows only now
    if (!f) throw std::runtime_error(path + ": could not write (disk full or not writable?)");
  });
}

NpyFloats read_npy_floats(const std::string& path) {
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

}  // namespace mvcnet::io
