// Background loading of batches: worker threads decode and assemble the batches the
// sampler plans, into a bounded prefetch window, so that training does not wait for
// image decoding. Batches come out in plan order whatever the number of workers.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "mvcnet/data/augmentation.h"
#include "mvcnet/data/frame_sampler.h"
#include "mvcnet/data/multiview_batch.h"

namespace mvcnet::data {

struct LoaderOptions {
  int workers = 2;
  int prefetch = 4;      // batches decoded ahead at most
  bool augment = false;  // single-view batches only (frames_per_sequence == 0)
  AugmentOptions augment_options;
  uint64_t seed = 0;
};

// Assembles the batch of one plan (used by the workers; also handy in tests).
MultiViewBatch assemble_batch(const SequenceDataset& dataset, const BatchPlan& plan,
                              const LoaderOptions& options, uint64_t augment_seed);

class BatchLoader {
 public:
  // Starts at (epoch, batch) and runs on through the epochs; in a data-parallel run of
  // `ranks` processes, assembles only rank `rank`'s share of every batch (share_of).
  BatchLoader(const SequenceDataset& dataset, const FrameSampler& sampler, LoaderOptions options,
              int64_t epoch = 0, int64_t batch = 0, int64_t rank = 0, int64_t ranks = 1);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  // The next batch in order; rethrows a worker's error (which names the file).
  MultiViewBatch next();
  // Position of the batch next() returns next (for checkpoints).
  int64_t epoch() const;
  int64_t batch() const;

 private:
  void work();
  std::pair<int64_t, int64_t> position(int64_t index) const;

  const SequenceDataset& dataset_;
  const FrameSampler& sampler_;
  LoaderOptions options_;
  int64_t first_index_;
  int64_t rank_, ranks_;  // global batch index of the starting position
  int64_t consumed_ = 0, claimed_ = 0;
  bool stop_ = false;
  struct Slot {
    MultiViewBatch batch;
    std::exception_ptr error;
  };
  std::map<int64_t, Slot> ready_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::thread> threads_;
};

}  // namespace mvcnet::data
