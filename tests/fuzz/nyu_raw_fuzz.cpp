// NYU Depth v2 raw files (mvcnet/data/nyu/nyu_raw): 16-bit PGM depth as any bytes, and
// the timestamps in raw file names.
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/data/nyu/nyu_raw.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const std::string bytes((const char*)data, size);
  const auto path = fuzz::write_file("nyu/d-1.0-1.pgm", bytes);
  try {
    const cv::Mat raw = data::nyu::read_raw_depth(path);
    if (raw.type() != CV_16UC1 || raw.empty()) fuzz::finding("raw depth not CV_16UC1");
    data::nyu::raw_depth_to_metres(raw);
  } catch (const std::exception&) {
  }
  try {
    data::nyu::raw_timestamp(bytes.substr(0, 64));
  } catch (const std::exception&) {
  }
  return 0;
}
