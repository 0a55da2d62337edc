#include "mvcnet/model/device.h"

#include <ATen/Context.h>
#include <c10/core/impl/DeviceGuardImplInterface.h>
#include <torch/cuda.h>

#include <stdexcept>

namespace mvcnet::model {
namespace {

// An XPU backend registers its device guard when it is compiled in (LibTorch 1.13 has
// no at::hasXPU).
bool has_xpu() { return c10::impl::hasDeviceGuardImpl(c10::DeviceType::XPU); }

}  // namespace

std::string available_devices() {
  std::string s = "cpu";
  for (int64_t i = 0; i < int64_t(torch::cuda::device_count()); ++i)
    s += ", cuda:" + std::to_string(i);
  if (at::hasMPS()) s += ", mps";
  if (has_xpu()) s += ", xpu";
  return s;
}

c10::Device parse_device(const std::string& text) {
  c10::optional<c10::Device> parsed;
  try {
    parsed = c10::Device(text);
  } catch (const c10::Error&) {
    throw std::invalid_argument("'" + text +
                                "' is not a device name LibTorch knows (cpu, cuda, cuda:1, mps, "
                                "xpu, ...); this build and machine have " +
                                available_devices());
  }
  const c10::Device d = *parsed;
  const auto unavailable = [&](const std::string& why) {
    return std::invalid_argument("device '" + text + "' is not available: " + why +
                                 "; this build and machine have " + available_devices());
  };
  switch (d.type()) {
    case c10::DeviceType::CPU:
      if (d.has_index() && d.index() != 0) throw unavailable("there is one CPU device, cpu");
      return d;
    case c10::DeviceType::CUDA: {
      const int64_t n = int64_t(torch::cuda::device_count());
      if (!torch::cuda::is_available())
        throw unavailable(at::hasCUDA() ? "this LibTorch build has CUDA, but no GPU is visible"
                                        : "this LibTorch build has no CUDA "
                                          "(torch::cuda::is_available() is false)");
      if (d.has_index() && d.index() >= n)
        throw unavailable("there are " + std::to_string(n) + " CUDA devices");
      return d;
    }
    case c10::DeviceType::MPS:
      if (!at::hasMPS()) throw unavailable("this LibTorch build has no MPS (Apple GPU) support");
      return d;
    case c10::DeviceType::XPU:
      if (!has_xpu()) throw unavailable("this LibTorch build has no XPU support");
      return d;
    default:
      throw unavailable(
          "training and fusion need a device that holds data and runs ATen "
          "(cpu, cuda, mps or xpu), not " +
          c10::DeviceTypeName(d.type(), /*lower_case=*/true));
  }
}

void move_to(torch::nn::Module& module, const c10::Device& device, c10::ScalarType floating) {
  module.to(device);
  torch::NoGradGuard no_grad;
  for (auto& p : module.parameters())
    if (p.is_floating_point() && p.scalar_type() != floating) p.set_data(p.data().to(floating));
  for (auto& b : module.buffers())
    if (b.is_floating_point() && b.scalar_type() != floating) b.set_data(b.data().to(floating));
}

void set_memory_format(torch::nn::Module& module, c10::MemoryFormat format) {
  torch::NoGradGuard no_grad;
  for (auto& p : module.parameters())
    if (p.dim() == 4) p.set_data(p.data().contiguous(format));
}

at::Tensor to_device(const at::Tensor& host, const c10::Device& device) {
  if (device.is_cpu()) return host;
  const bool pin = device.is_cuda();
  return (pin ? host.pin_memory() : host).to(device, /*non_blocking=*/pin);
}

}  // namespace mvcnet::model
