#include "mvcnet/data/frame_sampler.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "mvcnet/data/synth/random.h"

namespace mvcnet::data {
namespace {
// Fisher-Yates with the project's deterministic generator.
void shuffle(std::vector<int64_t>& v, synth::Rng& rng) {
  for (int64_t i = int64_t(v.size()) - 1; i > 0; --i)
    std::swap(v[i], v[int64_t(rng.uniform() * (i + 1)) % (i + 1)]);
}
}  // namespace

FrameSampler::FrameSampler(const SequenceDataset& dataset, SamplerOptions o)
    : dataset_(dataset), o_(o) {
  if (o.sequences_per_batch < 1)
    throw std::invalid_argument("sampler: sequences_per_batch must be >= 1");
  if (o.frames_per_sequence < 0 || o.initial_pool < 1 || o.pool_growth < 0 || o.growth_every < 1)
    throw std::invalid_argument(
        "sampler: frames_per_sequence >= 0, initial_pool >= 1, pool_growth >= 0, growth_every >= "
        "1");
  if (dataset.size() < o.sequences_per_batch)
    throw std::invalid_argument("sampler: " + std::to_string(dataset.size()) +
                                " sequences cannot fill a batch of " +
                                std::to_string(o.sequences_per_batch));
  for (int64_t i = 0; i < dataset.size(); ++i) {
    const auto& frames = dataset.sequence(i).frames;
    if (int64_t(frames.size()) < o.frames_per_sequence)
      throw std::invalid_argument(dataset.file(i) + ": has " + std::to_string(frames.size()) +
                                  " frames, a batch needs " +
                                  std::to_string(o.frames_per_sequence));
    std::vector<int64_t> idx(frames.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(), [&](int64_t a, int64_t b) {
      return std::abs(frames[a].offset) < std::abs(frames[b].offset);
    });
    by_distance_.push_back(idx);
  }
}

int64_t FrameSampler::batches_per_epoch() const { return dataset_.size() / o_.sequences_per_batch; }

int64_t FrameSampler::pool_size(int64_t epoch) const {
  return o_.initial_pool + o_.pool_growth * (epoch / o_.growth_every);
}

BatchPlan FrameSampler::plan(int64_t epoch, int64_t batch) const {
  if (batch < 0 || batch >= batches_per_epoch())
    throw std::out_of_range("sampler: batch index out of range");
  std::vector<int64_t> order(dataset_.size());
  std::iota(order.begin(), order.end(), 0);
  synth::Rng epoch_rng(synth::mix64(o_.seed * 0x9E3779B97F4A7C15ULL + uint64_t(epoch)));
  shuffle(order, epoch_rng);
  BatchPlan p;
  for (int64_t k = 0; k < o_.sequences_per_batch; ++k) {
    const int64_t seq = order[batch * o_.sequences_per_batch + k];
    BatchPlan::Item item{seq, {}};
    if (o_.frames_per_sequence > 0) {
      const auto& near = by_distance_[seq];
      const int64_t n = std::min<int64_t>(int64_t(near.size()),
                                          std::max(o_.frames_per_sequence, pool_size(epoch)));
      std::vector<int64_t> pool(near.begin(), near.begin() + n);
      synth::Rng rng(
          synth::mix64(o_.seed ^ (uint64_t(epoch) << 32) ^ uint64_t(seq) * 0xD1B54A32D192ED03ULL));
      shuffle(pool, rng);
      item.frames.assign(pool.begin(), pool.begin() + o_.frames_per_sequence);
    }
    p.items.push_back(item);
  }
  return p;
}

BatchPlan share_of(const BatchPlan& plan, int64_t rank, int64_t ranks) {
  const int64_t n = int64_t(plan.items.size());
  if (ranks < 1 || rank < 0 || rank >= ranks)
    throw std::invalid_argument("share_of: rank " + std::to_string(rank) + " of " +
                                std::to_string(ranks));
  if (n % ranks != 0)
    throw std::invalid_argument("a batch of " + std::to_string(n) +
                                " sequences cannot be split evenly over " + std::to_string(ranks) +
                                " processes");
  BatchPlan share;
  const int64_t per = n / ranks;
  share.first_item = plan.first_item + rank * per;
  share.items.assign(plan.items.begin() + rank * per, plan.items.begin() + (rank + 1) * per);
  return share;
}

}  // namespace mvcnet::data
