// Sequence files (mvcnet/io/sequence_file): read, and what reads back written again.
#include <cmath>
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/io/sequence_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const auto path = fuzz::write_file("seq/sequence.yaml", std::string((const char*)data, size));
  io::Sequence s;
  try {
    s = io::read_sequence(path, /*check_files=*/false);
  } catch (const std::exception&) {
    return 0;
  }
  // A version 1 file has no world pose; writing (always version 2) needs one.
  if (!s.T_world_key) s.T_world_key = Eigen::Matrix4d::Identity();
  const auto again = (fuzz::scratch() / "seq/again.yaml").string();
  io::write_sequence(again, s);
  const auto back = io::read_sequence(again, false);
  if (back.frames.size() != s.frames.size() || back.keyframe_rgb != s.keyframe_rgb ||
      back.camera.fx != s.camera.fx || back.depth_scale != s.depth_scale)
    fuzz::finding("a sequence read back differently after writing it");
  for (size_t i = 0; i < s.frames.size(); ++i)
    if (!(back.frames[i].T_key_frame - s.frames[i].T_key_frame).isZero(1e-9))
      fuzz::finding("a pose read back differently after writing it");
  if (!back.T_world_key || !(*back.T_world_key - *s.T_world_key).isZero(1e-9))
    fuzz::finding("the keyframe's world pose read back differently after writing it");
  return 0;
}
