#include "mvcnet/io/npy.h"

#include <fstream>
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

}  // namespace mvcnet::io
