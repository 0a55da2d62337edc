#include "mvcnet/dist/gradient_buckets.h"

#include <ATen/ATen.h>
#include <torch/csrc/autograd/generated/variable_factories.h>
#include <torch/utils.h>

#include <chrono>
#include <stdexcept>

namespace mvcnet::dist {

GradientBuckets::GradientBuckets(const std::vector<torch::Tensor>& parameters,
                                 std::shared_ptr<World> world, int64_t bucket_bytes)
    : world_(std::move(world)) {
  if (bucket_bytes < 1) throw std::invalid_argument("GradientBuckets: bucket_bytes must be >= 1");
  Bucket open;
  int64_t open_bytes = 0;
  auto close = [&] {
    if (open.parameters.empty()) return;
    int64_t n = 0;
    for (const auto& p : open.parameters) n += p.numel();
    open.flat = torch::zeros({n}, open.parameters.front().options().requires_grad(false));
    buckets_.push_back(std::move(open));
    open = Bucket{};
    open_bytes = 0;
  };
  for (auto it = parameters.rbegin(); it != parameters.rend(); ++it) {
    if (!it->requires_grad()) continue;
    if (!open.parameters.empty() && (open.parameters.front().scalar_type() != it->scalar_type() ||
                                     open.parameters.front().device() != it->device()))
      close();
    open.parameters.push_back(*it);
    open_bytes += int64_t(it->numel() * it->element_size());
    bytes_ += int64_t(it->numel() * it->element_size());
    if (open_bytes >= bucket_bytes) close();
  }
  close();
}

void GradientBuckets::average() {
  if (world_->size() == 1) return;  // one process: its gradients are the mean
  const auto t0 = std::chrono::steady_clock::now();
  torch::NoGradGuard no_grad;
  std::vector<Pending> pending;
  for (auto& b : buckets_) {
    int64_t offset = 0;
    for (const auto& p : b.parameters) {
      auto slot = b.flat.slice(0, offset, offset + p.numel());
      if (p.grad().defined())
        slot.copy_(p.grad().reshape({-1}));
      else
        slot.zero_();
      offset += p.numel();
    }
    pending.push_back(world_->sum_async(b.flat));
  }
  const double scale = 1.0 / double(world_->size());
  for (size_t k = 0; k < buckets_.size(); ++k) {
    pending[k].wait();
    auto& b = buckets_[k];
    b.flat.mul_(scale);
    int64_t offset = 0;
    for (auto p : b.parameters) {
      auto mean = b.flat.slice(0, offset, offset + p.numel()).view(p.sizes());
      if (p.grad().defined())
        p.mutable_grad().copy_(mean);
      else
        p.mutable_grad() = mean.clone();
      offset += p.numel();
    }
  }
  last_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace mvcnet::dist
