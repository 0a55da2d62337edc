#include "mvcnet/io/zip_integrity.h"

#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <stdexcept>

namespace mvcnet::io {
namespace {

// Little-endian fields of the zip headers (APPNOTE.TXT, sections 4.3.7, 4.3.12, 4.3.16).
constexpr uint32_t kLocalHeader = 0x04034b50, kCentralHeader = 0x02014b50,
                   kEndOfDirectory = 0x06054b50;
constexpr size_t kLocalSize = 30, kCentralSize = 46, kEndSize = 22;
constexpr uint32_t kZip64 = 0xffffffff;

class Bytes {
 public:
  Bytes(const std::string& b, const std::string& path) : b_(b), path_(path) {}
  uint32_t u16(size_t at) const {
    return need(at, 2), uint32_t(byte(at)) | uint32_t(byte(at + 1)) << 8;
  }
  uint32_t u32(size_t at) const { return need(at, 4), u16(at) | u16(at + 2) << 16; }
  void need(size_t at, size_t n) const {
    if (at > b_.size() || n > b_.size() - at) fail("truncated");
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(path_ + ": damaged model file (" + what +
                             "); neither a checkpoint nor a TorchScript model can be read from it");
  }
  size_t size() const { return b_.size(); }
  const char* data(size_t at) const { return b_.data() + at; }

 private:
  unsigned char byte(size_t at) const { return static_cast<unsigned char>(b_[at]); }
  const std::string& b_;
  const std::string& path_;
};

// The CRC-32 of a deflated record's contents, inflated in chunks (never more than the
// `size` its header promises).
uLong inflated_crc(const Bytes& z, size_t data, uint32_t packed, uint32_t size,
                   const std::string& name) {
  z_stream s{};
  if (inflateInit2(&s, -MAX_WBITS) != Z_OK) z.fail("cannot start inflating '" + name + "'");
  s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(z.data(data)));
  s.avail_in = packed;
  unsigned char chunk[1 << 14];
  uLong sum = crc32(0L, Z_NULL, 0);
  uint64_t total = 0;
  int status = Z_OK;
  while (status == Z_OK) {
    s.next_out = chunk;
    s.avail_out = sizeof chunk;
    status = inflate(&s, Z_NO_FLUSH);
    const uInt got = uInt(sizeof chunk - s.avail_out);
    total += got;
    if ((status != Z_OK && status != Z_STREAM_END) || total > size || (got == 0 && status == Z_OK))
      break;
    sum = crc32(sum, chunk, got);
  }
  inflateEnd(&s);
  if (status != Z_STREAM_END || total != size)
    z.fail("record '" + name + "' does not inflate to its " + std::to_string(size) + " bytes");
  return sum;
}

}  // namespace

void check_zip_integrity(const std::string& bytes, const std::string& path) {
  const Bytes z(bytes, path);
  if (z.size() < kEndSize) z.fail("too short for a zip archive");
  // The end-of-directory record: the last 22 bytes, or earlier by a comment of < 64 KiB.
  size_t end = std::string::npos;
  for (size_t at = z.size() - kEndSize + 1; at-- > 0 && z.size() - at <= kEndSize + 0xffff;)
    if (z.u32(at) == kEndOfDirectory) {
      end = at;
      break;
    }
  if (end == std::string::npos) z.fail("no zip end-of-directory record");
  const uint32_t entries = z.u16(end + 10), directory_size = z.u32(end + 12),
                 directory = z.u32(end + 16);
  if (entries == 0xffff || directory == kZip64 || directory_size == kZip64) return;  // ZIP64
  z.need(directory, directory_size);
  size_t at = directory;
  for (uint32_t i = 0; i < entries; ++i) {
    if (z.u32(at) != kCentralHeader) z.fail("entry " + std::to_string(i) + " of the directory");
    const uint32_t method = z.u16(at + 10), crc = z.u32(at + 16), packed = z.u32(at + 20),
                   size = z.u32(at + 24), name_length = z.u16(at + 28),
                   extra_length = z.u16(at + 30), comment_length = z.u16(at + 32),
                   local = z.u32(at + 42);
    z.need(at + kCentralSize, name_length);
    const std::string name(z.data(at + kCentralSize), name_length);
    at += kCentralSize + name_length + extra_length + comment_length;
    if (packed == kZip64 || size == kZip64 || local == kZip64) continue;
    if (z.u32(local) != kLocalHeader) z.fail("no local header for record '" + name + "'");
    const size_t data = size_t(local) + kLocalSize + z.u16(local + 26) + z.u16(local + 28);
    z.need(data, packed);
    uLong sum = crc32(0L, Z_NULL, 0);
    if (method == 0) {  // stored
      if (packed != size) z.fail("record '" + name + "' has inconsistent sizes");
      sum = crc32(sum, reinterpret_cast<const Bytef*>(z.data(data)), uInt(size));
    } else if (method == 8) {  // deflated (LibTorch compresses TorchScript's source records)
      sum = inflated_crc(z, data, packed, size, name);
    } else {
      z.fail("record '" + name + "' uses compression method " + std::to_string(method));
    }
    if (uint32_t(sum) != crc) z.fail("record '" + name + "' fails its CRC-32 check");
  }
}

}  // namespace mvcnet::io
