// Sequence files of a split: mvcnet-synth and mvcnet-prepare-nyu write splits.yaml
// (train / test scene lists) at the top of their output; mvcnet-track's output for a
// dataset keeps the scene folder names, so the same file selects its sequences.
#pragma once

#include <string>
#include <vector>

namespace mvcnet::data {

// Sequence files under `inputs` (folders or files, as SequenceDataset::find_sequence_files).
// With a split name, each folder must hold splits.yaml and only the sequences of the
// scenes it lists under that name are taken. Errors name the folder, file or split.
std::vector<std::string> split_sequence_files(const std::vector<std::string>& inputs,
                                              const std::string& split);

// The files among `files` whose keyframe lies in scene `scene` (the name of the dataset
// folder its sequence file names, as mvcnet-map groups them). Throws naming `option`
// and the scenes there are when none does.
std::vector<std::string> scene_sequence_files(const std::vector<std::string>& files,
                                              const std::string& scene, const std::string& option);

}  // namespace mvcnet::data
