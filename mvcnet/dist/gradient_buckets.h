// Gradient averaging over the ranks of a data-parallel run, the job of DDP's reducer
// (c10d::Reducer itself is not usable with Debian's headers): after backward the
// gradients are packed, in reverse registration order, into buckets of about
// `bucket_bytes`; every bucket's all-reduce is issued before the first is waited for,
// so packing and unpacking overlap the communication of the other buckets. Averaging
// after backward rather than during it: the classifiers of the multi-view variants take
// gradients from several places in the graph, so no gradient is final before backward
// ends, and on a CPU the communication would compete with backward for the cores.
#pragma once

#include <torch/types.h>

#include <memory>
#include <vector>

#include "mvcnet/dist/world.h"

namespace mvcnet::dist {

// PyTorch DDP buckets its first gradients in 1 MiB and the rest in 25 MiB; a few MiB
// keeps several all-reduces in flight for this project's models (width 0.25: 9 MB of
// gradients, full width: 176 MB).
constexpr int64_t kDefaultBucketBytes = int64_t(4) << 20;

class GradientBuckets {
 public:
  GradientBuckets(const std::vector<torch::Tensor>& parameters, std::shared_ptr<World> world,
                  int64_t bucket_bytes = kDefaultBucketBytes);
  // Every parameter's .grad replaced by the mean over the ranks (a parameter without a
  // gradient on this rank counts as zero, and gets the mean; every parameter of this
  // project's variants gets one every step). One process: nothing to do.
  void average();

  int64_t buckets() const { return int64_t(buckets_.size()); }
  int64_t bytes() const { return bytes_; }               // gradient bytes each rank sends per step
  double last_seconds() const { return last_seconds_; }  // the last average(), pack to unpack

 private:
  struct Bucket {
    std::vector<torch::Tensor> parameters;
    torch::Tensor flat;
  };
  std::shared_ptr<World> world_;
  std::vector<Bucket> buckets_;
  int64_t bytes_ = 0;
  double last_seconds_ = 0;
};

}  // namespace mvcnet::dist
