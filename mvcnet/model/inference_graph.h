// Frozen inference graphs of exported models (torch.jit.freeze): BatchNorm folded into
// the convolutions, weights inlined as constants in channels-last layout, dead outputs
// (the four coarser heads) removed. On this project's machine it runs FuseNet-SF3 1.2x
// faster than the plain traced graph, and faster than torch.jit.optimize_for_inference's
// oneDNN-layout graph, whose constants LibTorch 1.13 also cannot load back once saved
// (docs/benchmarks.md).
#pragma once

#include <torch/script.h>

#include <string>
#include <vector>

namespace mvcnet::model {

// Which graph a Predictor runs and mvcnet-export writes.
enum class InferenceGraph {
  frozen,  // freeze_for_inference's: inference only, fastest
  plain,   // parameters as attributes: trainable, movable with .to()
};
InferenceGraph inference_graph_from_string(const std::string& text);  // "frozen" | "plain"
std::string to_string(InferenceGraph graph);

// The attributes of an export (torchscript_export.h) that freezing keeps: what Predictor
// and Python users read after freezing.
const std::vector<std::string>& exported_members();

// True for a module freeze_for_inference returned: no "training" attribute (the rule
// torch.jit.optimize_for_inference uses) and no parameters (exports written before
// issue 15 lack the attribute too, but keep their parameters).
bool is_frozen(const torch::jit::Module& module);

// A frozen copy of a plain export (on the device its tensors are on): 4-D weights turned
// channels-last first, so that the folded convolutions keep that layout. forward and
// exported_members() stay, everything else is inlined; fuse is defined again on the
// frozen module, calling its forward (frozen with it, it would carry a second, unfolded
// copy of the network and its weights: LibTorch optimises only forward).
torch::jit::Module freeze_for_inference(const torch::jit::Module& plain);

}  // namespace mvcnet::model
