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

}  // namespace mvcnet::data
