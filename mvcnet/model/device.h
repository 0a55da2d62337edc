// The device a user names (train.device, mvcnet-fuse --device): any string LibTorch
// parses (cpu, cuda, cuda:1, mps, xpu, ...) that this LibTorch build can run here.
#pragma once

#include <ATen/core/Tensor.h>
#include <c10/core/Device.h>
#include <torch/nn/module.h>

#include <string>

namespace mvcnet::model {

// Throws std::invalid_argument saying what is wrong with `text` and which devices this
// build and machine have; callers prefix the key or argument that gave it.
c10::Device parse_device(const std::string& text);

// The devices this build and machine can run, e.g. "cpu, cuda:0, cuda:1".
std::string available_devices();

// A host tensor onto `device`: through page-locked memory and a non-blocking copy on CUDA
// (pinning is a CUDA facility), a plain copy elsewhere, itself on the CPU.
at::Tensor to_device(const at::Tensor& host, const c10::Device& device);

// A module's parameters and buffers onto `device`, its floating-point ones converted to
// `floating`. (Module::to(dtype) in C++ converts integer buffers too, such as batch
// norm's num_batches_tracked, which Python's does not.)
void move_to(torch::nn::Module& module, const c10::Device& device, c10::ScalarType floating);

// A module's 4-D parameters (convolution weights) in `format` (ChannelsLast: NHWC in
// memory). The convolutions' outputs follow their weights' layout, so the whole network
// then runs in it; values, and what checkpoints store, are unchanged.
void set_memory_format(torch::nn::Module& module, c10::MemoryFormat format);

}  // namespace mvcnet::model
