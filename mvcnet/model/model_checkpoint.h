// The model part of a checkpoint: weights, buffers and ModelInfo in one
// torch::serialize archive. (The trainer adds optimiser and sampler state under other
// keys of the same archive.)
#pragma once

#include <torch/torch.h>

#include <string>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/model_info.h"

namespace mvcnet::model {

void write_model(torch::serialize::OutputArchive& archive, FuseNet& net, const ModelInfo& info);
// Builds the network from the archive's ModelInfo and loads its weights.
std::pair<FuseNet, ModelInfo> read_model(torch::serialize::InputArchive& archive,
                                         const std::string& source);

// Opens a torch::serialize archive (checkpoints and TorchScript files both are);
// errors name the file: missing, or not such an archive.
// Tensors are mapped onto `device` whatever device wrote them.
torch::serialize::InputArchive open_archive(const std::string& path,
                                            const torch::Device& device = torch::kCPU);
// The same for a file's bytes already in memory; errors name `path`.
torch::serialize::InputArchive open_archive_bytes(const std::string& path,
                                                  const std::string& contents,
                                                  const torch::Device& device = torch::kCPU);

// Atomic file write / read of just the model. Errors name the file and the key.
void save_model_checkpoint(const std::string& path, FuseNet& net, const ModelInfo& info);
std::pair<FuseNet, ModelInfo> load_model_checkpoint(const std::string& path);

}  // namespace mvcnet::model
