// The image readers (mvcnet/io/image_io): colour, depth and label files as any bytes;
// whatever is accepted has the type the reader promises.
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/io/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const auto path = fuzz::write_file("image/input.png", std::string((const char*)data, size));
  try {
    if (io::read_color(path).type() != CV_8UC3) fuzz::finding("colour not CV_8UC3");
  } catch (const std::exception&) {
  }
  try {
    const cv::Mat d = io::read_depth(path, 5000);
    if (d.type() != CV_32FC1) fuzz::finding("depth not CV_32FC1");
  } catch (const std::exception&) {
  }
  try {
    if (io::read_labels(path).type() != CV_8UC1) fuzz::finding("labels not CV_8UC1");
  } catch (const std::exception&) {
  }
  return 0;
}
