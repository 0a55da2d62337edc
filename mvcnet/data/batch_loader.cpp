#include "mvcnet/data/batch_loader.h"

#include <omp.h>

#include <stdexcept>

#include "mvcnet/data/synth/random.h"
#include "mvcnet/geometry/se3.h"

namespace mvcnet::data {

MultiViewBatch assemble_batch(const SequenceDataset& dataset, const BatchPlan& plan,
                              const LoaderOptions& options, uint64_t augment_seed) {
  std::vector<torch::Tensor> key_rgb, key_depth, key_labels, key_K, frame_rgb, frame_depth, T,
      frame_K;
  const bool multi_view = !plan.items.empty() && !plan.items[0].frames.empty();
  for (size_t k = 0; k < plan.items.size(); ++k) {
    const auto& item = plan.items[k];
    View key = dataset.keyframe(item.sequence);
    if (options.augment && !multi_view)
      key =
          augment(key, options.augment_options, augment_seed * 131 + uint64_t(plan.first_item) + k);
    key_rgb.push_back(key.rgb);
    key_depth.push_back(key.depth);
    key_labels.push_back(key.labels);
    key_K.push_back(key.K);
    if (!multi_view) continue;
    std::vector<torch::Tensor> rgb, depth, poses, Ks;
    for (int64_t j : item.frames) {
      View f = dataset.frame(item.sequence, j);
      rgb.push_back(f.rgb);
      depth.push_back(f.depth);
      Ks.push_back(f.K);
      const Eigen::Matrix4d T_frame_key =
          geometry::rigid_inverse(dataset.sequence(item.sequence).frames[j].T_key_frame);
      const Eigen::Matrix<float, 4, 4, Eigen::RowMajor> m = T_frame_key.cast<float>();
      poses.push_back(
          torch::from_blob(const_cast<float*>(m.data()), {4, 4}, torch::kFloat).clone());
    }
    frame_rgb.push_back(torch::stack(rgb));
    frame_depth.push_back(torch::stack(depth));
    T.push_back(torch::stack(poses));
    frame_K.push_back(torch::stack(Ks));
  }
  MultiViewBatch b;
  b.key_rgb = torch::stack(key_rgb);
  b.key_depth = torch::stack(key_depth);
  b.key_labels = torch::stack(key_labels);
  b.key_K = torch::stack(key_K);
  if (multi_view) {
    b.frame_rgb = torch::stack(frame_rgb);
    b.frame_depth = torch::stack(frame_depth);
    b.T_frame_key = torch::stack(T);
    b.frame_K = torch::stack(frame_K);
  }
  b.first_sequence = plan.first_item;
  return b;
}

BatchLoader::BatchLoader(const SequenceDataset& dataset, const FrameSampler& sampler,
                         LoaderOptions options, int64_t epoch, int64_t batch, int64_t rank,
                         int64_t ranks)
    : dataset_(dataset), sampler_(sampler), options_(options), rank_(rank), ranks_(ranks) {
  if (options.workers < 1 || options.prefetch < 1)
    throw std::invalid_argument("loader: workers and prefetch must be >= 1");
  if (sampler.batches_per_epoch() < 1)
    throw std::invalid_argument("loader: the sampler plans no batch");
  share_of(sampler.plan(0, 0), rank, ranks);  // throws when the batch does not split
  first_index_ = epoch * sampler.batches_per_epoch() + batch;
  for (int i = 0; i < options.workers; ++i) threads_.emplace_back([this] { work(); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
}

std::pair<int64_t, int64_t> BatchLoader::position(int64_t index) const {
  const int64_t g = first_index_ + index, n = sampler_.batches_per_epoch();
  return {g / n, g % n};
}

int64_t BatchLoader::epoch() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return position(consumed_).first;
}

int64_t BatchLoader::batch() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return position(consumed_).second;
}

void BatchLoader::work() {
  omp_set_num_threads(1);  // this thread's OpenMP teams: the workers are the parallelism
  for (;;) {
    int64_t index;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || claimed_ < consumed_ + options_.prefetch; });
      if (stop_) return;
      index = claimed_++;
    }
    Slot slot;
    try {
      const auto [e, b] = position(index);
      const uint64_t key = synth::mix64(options_.seed ^ uint64_t(first_index_ + index));
      slot.batch =
          assemble_batch(dataset_, share_of(sampler_.plan(e, b), rank_, ranks_), options_, key);
      // Label pooling keyed by the global batch: every rank, and a resumed run, pools the
      // same labels whatever its random generator.
      slot.batch.label_seed = int64_t(synth::mix64(key ^ 0x6C6162656CULL) >> 1);
    } catch (...) {
      slot.error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_[index] = std::move(slot);
    }
    cv_.notify_all();
  }
}

MultiViewBatch BatchLoader::next() {
  std::unique_lock<std::mutex> lock(mutex_);
  const int64_t index = consumed_;
  cv_.wait(lock, [&] { return ready_.count(index) > 0; });
  Slot slot = std::move(ready_[index]);
  ready_.erase(index);
  ++consumed_;
  lock.unlock();
  cv_.notify_all();
  if (slot.error) std::rethrow_exception(slot.error);
  return slot.batch;
}

}  // namespace mvcnet::data
