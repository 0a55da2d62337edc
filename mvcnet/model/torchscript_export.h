// TorchScript export of a FuseNet. The network graph is traced from the C++ modules
// themselves (one source of truth for the architecture); the TorchScript methods
// around it (input check, multi-view fusion) call the traced graph and the custom ops.
#pragma once

#include <torch/script.h>

#include <string>

#include "mvcnet/model/fusenet.h"
#include "mvcnet/model/inference_graph.h"
#include "mvcnet/model/model_info.h"

namespace mvcnet::model {

// Methods of the returned module (inputs: RGB in [0, 1], depth in metres, at
// info.height x info.width; the traced graph is specialised to that resolution):
//   forward(rgb [B,3,H,W], depth [B,1,H,W]) -> finest-scale class scores [B,K,H,W]
//   fuse(rgb [N,3,H,W], depth [N,1,H,W], T_frame_key [N,4,4], K [3,3]) -> [1,K,H,W]:
//     view 0 is the keyframe; the other views' scores are warped into it and summed
//     (Bayesian fusion, the same rule as model::bayesian_fuse, tested against it)
// Attributes: class_names, num_classes, height, width, input_rgb_mean, input_rgb_std,
// depth_normalization, max_depth, occlusion_tol, variant.
// Loading needs libmvcnet_ops (torch.ops.load_library in Python). The module is plain
// (InferenceGraph::plain): parameters and buffers are attributes.
torch::jit::Module export_torchscript(FuseNet& net, const ModelInfo& info);

// The attribute an export keeps a parameter or buffer of the C++ module under (its
// dotted name with '.' -> '_').
std::string export_attribute_name(const std::string& dotted);

// Defines the module's fuse method (above) on an export, plain or frozen.
void define_fuse(torch::jit::Module& module);

// export_torchscript, frozen for inference unless `graph` is plain, and an atomic save.
// A frozen file loads on any device with torch.jit.load(path, map_location) but cannot be
// trained or moved with .to(); the plain one can.
// The archive records `writer` (extra/mvcnet_writer) so that a tool can tell its own
// earlier output from any other file before replacing it. Exports are float32: a float64
// network is refused (model::move_to it first).
void save_torchscript(FuseNet& net, const ModelInfo& info, const std::string& path,
                      InferenceGraph graph = InferenceGraph::frozen,
                      const std::string& writer = "mvcnet");

// Whether `path` is an intact TorchScript archive that save_torchscript wrote for
// `writer`. Never throws: any other file (or none) is false.
bool is_export_written_by(const std::string& path, const std::string& writer);

}  // namespace mvcnet::model
