// TUM RGB-D folders (mvcnet/data/tum_dataset): rgb.txt, depth.txt, groundtruth.txt and
// camera.yaml, read as a dataset; the lists also read alone.
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/data/tum_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const auto parts = fuzz::parts_of(data, size, 4);
  const auto rgb = fuzz::write_file("tum/rgb.txt", parts[0]);
  fuzz::write_file("tum/depth.txt", parts[1]);
  const auto gt = fuzz::write_file("tum/groundtruth.txt", parts[2]);
  std::filesystem::remove(fuzz::scratch() / "tum/camera.yaml");
  if (!parts[3].empty()) fuzz::write_file("tum/camera.yaml", parts[3]);
  try {
    data::read_tum_list(rgb);
  } catch (const std::exception&) {
  }
  try {
    data::read_tum_trajectory(gt);
  } catch (const std::exception&) {
  }
  try {
    const auto d = data::read_tum_dataset((fuzz::scratch() / "tum").string());
    if (!(d.camera.fx > 0 && d.camera.fy > 0 && d.camera.width > 0 && d.camera.height > 0))
      fuzz::finding("a dataset was accepted with a camera that cannot project");
    if (!(d.depth_scale > 0)) fuzz::finding("a dataset was accepted with depth_scale <= 0");
  } catch (const std::exception&) {
  }
  return 0;
}
