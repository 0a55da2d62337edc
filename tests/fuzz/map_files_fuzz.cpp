// The files mvcnet-map reads besides sequence files (issue 29): a PLY mesh (the synthetic
// world's true mesh.ply) and a float32 .npy (the keyframes' class probabilities). Each may
// refuse (std::runtime_error naming the file); none may crash, and what is accepted is
// consistent (counts that agree with the data read).
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/io/npy_floats.h"
#include "mvcnet/io/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const auto parts = fuzz::parts_of(data, size, 2);
  try {
    const auto mesh = io::read_ply(fuzz::write_file("map_files/mesh.ply", parts[0]));
    for (const auto& t : mesh.triangles)
      for (int k = 0; k < 3; ++k)
        if (t[k] < 0 || size_t(t[k]) >= mesh.positions.size())
          fuzz::finding("a triangle index outside the vertices");
    if (!mesh.labels.empty() && mesh.labels.size() != mesh.positions.size())
      fuzz::finding("labels and vertices differ in number");
  } catch (const std::runtime_error&) {
  }
  try {
    const auto npy = io::read_npy_floats(fuzz::write_file("map_files/p.npy", parts[1]));
    size_t n = 1;
    for (const auto d : npy.shape) n *= size_t(d);
    if (n != npy.values.size()) fuzz::finding("the .npy shape does not match its values");
  } catch (const std::runtime_error&) {
  }
  return 0;
}
