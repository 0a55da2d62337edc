// The replicas of a data-parallel run as the model sees them: how many there are and a
// sum across them. The dist layer provides one; the model never knows how it is done,
// and a single process needs none.
#pragma once

#include <torch/types.h>

namespace mvcnet::model {

class ReplicaGroup {
 public:
  virtual ~ReplicaGroup() = default;
  virtual int64_t size() const = 0;
  // In place; every replica calls it with the same shape, in the same order.
  virtual void sum(torch::Tensor& t) = 0;
};

}  // namespace mvcnet::model
