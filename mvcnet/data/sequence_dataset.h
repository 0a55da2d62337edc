// A set of sequence files (one keyframe + tracked frames each), loaded view by view at
// the network resolution.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "mvcnet/io/sequence_file.h"

namespace mvcnet::data {

// One image of a sequence at the network resolution, camera scaled with the resize.
struct View {
  torch::Tensor rgb;     // [3,H,W] RGB in [0,1]
  torch::Tensor depth;   // [1,H,W] metres, 0 = missing
  torch::Tensor labels;  // [H,W] int64 (keyframes only; undefined for frames)
  torch::Tensor K;       // [3,3]
};

class SequenceDataset {
 public:
  // Every *.yaml under each folder's sequences/ subfolders (or the folder itself), or
  // explicit sequence files; sorted, so the order does not depend on the file system.
  static std::vector<std::string> find_sequence_files(
      const std::vector<std::string>& folders_or_files);

  SequenceDataset(std::vector<std::string> sequence_files, int64_t width, int64_t height);

  int64_t size() const { return int64_t(sequences_.size()); }
  const io::Sequence& sequence(int64_t i) const { return sequences_.at(i); }
  const std::string& file(int64_t i) const { return files_.at(i); }
  int64_t width() const { return width_; }
  int64_t height() const { return height_; }

  // The keyframe, with its labels; an unlabelled one (keyframe.labels "", as mvcnet-track
  // writes for a recording without labels) is refused unless `need_labels` is false
  // (fusion: the labels are only written beside the predictions).
  View keyframe(int64_t i, bool need_labels = true) const;
  View frame(int64_t i, int64_t j) const;  // sequences_[i].frames[j]

 private:
  View load(const io::Sequence& s, const std::string& rgb, const std::string& depth,
            const std::string* labels, const std::string& field) const;
  std::vector<std::string> files_;
  std::vector<io::Sequence> sequences_;
  int64_t width_, height_;
};

}  // namespace mvcnet::data
