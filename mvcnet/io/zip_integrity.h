// LibTorch 1.13 reads the records of its archives (checkpoints, TorchScript files)
// without checking their CRC-32, and parses what it reads: a damaged file can crash it
// (found by the checkpoint fuzz target: one changed byte in a TorchScript source record
// sent its type parser into a SEGV). The archive is a zip file; this checks every
// stored record against its CRC-32 before LibTorch sees the bytes.
#pragma once

#include <string>

namespace mvcnet::io {

// Throws std::runtime_error naming `path` and the record unless `bytes` is a zip
// archive whose central directory, local headers and stored (uncompressed) records are
// consistent and intact (stored and deflated records). ZIP64 archives (over 4 GiB;
// their sizes are not in these headers) are left to the reader.
void check_zip_integrity(const std::string& bytes, const std::string& path);

}  // namespace mvcnet::io
