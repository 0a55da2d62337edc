// Which sequences and frames make each batch of an epoch (paper Sec. IV): sequences
// shuffled every epoch; frames drawn from a pool of the nearest ones that grows by
// `pool_growth` further-away frames every `growth_every` epochs; shuffled within the
// sequence. A function of (seed, epoch) only, so training can resume exactly.
#pragma once

#include <cstdint>
#include <vector>

#include "mvcnet/data/sequence_dataset.h"

namespace mvcnet::data {

struct SamplerOptions {
  int64_t sequences_per_batch = 2;
  int64_t frames_per_sequence = 2;  // F; 0 = single-view batches (keyframes only)
  int64_t initial_pool = 10;        // nearest frames available in the first epochs
  int64_t pool_growth = 10;         // further-away frames added ...
  int64_t growth_every = 5;         // ... every this many epochs
  uint64_t seed = 0;
};

struct BatchPlan {
  struct Item {
    int64_t sequence;
    std::vector<int64_t> frames;  // indices into the sequence's frames
  };
  std::vector<Item> items;
  int64_t first_item = 0;  // the global batch's index of items[0] (non-zero in a rank's share)
};

// Rank `rank`'s share of a batch split over `ranks` data-parallel processes: the
// contiguous items [rank * n / ranks, (rank + 1) * n / ranks); the shares' union is the
// plan. n must be a multiple of ranks (std::invalid_argument naming both otherwise).
BatchPlan share_of(const BatchPlan& plan, int64_t rank, int64_t ranks);

class FrameSampler {
 public:
  FrameSampler(const SequenceDataset& dataset, SamplerOptions options);
  int64_t batches_per_epoch() const;  // the last partial batch of an epoch is dropped
  int64_t pool_size(int64_t epoch) const;
  BatchPlan plan(int64_t epoch, int64_t batch) const;

 private:
  const SequenceDataset& dataset_;
  SamplerOptions o_;
  std::vector<std::vector<int64_t>> by_distance_;  // per sequence: frame indices, nearest first
};

}  // namespace mvcnet::data
