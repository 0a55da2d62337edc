#include "mvcnet/live/keyframe_fusion.h"

#include <algorithm>
#include <cstdint>
#include <stdexcept>

#include "mvcnet/geometry/se3.h"
#include "mvcnet/model/bayesian_fusion.h"

namespace mvcnet::live {

at::Tensor frame_key_pose(const Eigen::Matrix4d& T_key_frame) {
  const Eigen::Matrix<float, 4, 4, Eigen::RowMajor> m =
      geometry::rigid_inverse(T_key_frame).cast<float>();
  return at::from_blob(const_cast<float*>(m.data()), {4, 4}, at::kFloat).clone();
}

KeyframeFusion::KeyframeFusion(int keyframe, int first_view, at::Tensor key_depth, at::Tensor K,
                               double occlusion_tol, int batch)
    : keyframe_(keyframe),
      first_view_(first_view),
      key_depth_(std::move(key_depth)),
      K_(std::move(K)),
      occlusion_tol_(occlusion_tol),
      batch_(batch) {
  if (batch < 1) throw std::invalid_argument("KeyframeFusion: batch must be at least 1");
}

void KeyframeFusion::add_view(const io::SequenceFrame& view) {
  if (views_final_) throw std::logic_error("KeyframeFusion::add_view after views_final");
  if (!views_.empty() && view.offset <= views_.back().offset)
    throw std::logic_error("KeyframeFusion::add_view: views must come in offset order");
  views_.push_back(view);
}

int KeyframeFusion::lowest_needed() const {
  if (next_ < views_.size()) return keyframe_ + views_[next_].offset;
  // Views not added yet: any from first_view (aligned poses come all at once), or after
  // the last one added (chained poses come in order).
  if (!views_final_) return views_.empty() ? first_view_ : keyframe_ + views_.back().offset + 1;
  return INT32_MAX;
}

void KeyframeFusion::fuse(const std::vector<const ViewScores*>& chunk,
                          const std::vector<io::SequenceFrame>& views) {
  std::vector<at::Tensor> scores, depth, T;
  for (size_t i = 0; i < chunk.size(); ++i) {
    scores.push_back(chunk[i]->scores);
    depth.push_back(chunk[i]->depth);
    T.push_back(frame_key_pose(views[i].T_key_frame));
  }
  chunk_sums_.push_back(model::warped_score_sum(at::cat(scores), key_depth_, at::cat(depth),
                                                at::stack(T).to(key_depth_.device()), K_,
                                                occlusion_tol_));
  fused_views_.insert(fused_views_.end(), views.begin(), views.end());
}

bool KeyframeFusion::advance(const ScoresLookup& lookup) {
  if (done_) return true;
  if (!key_known_) {
    const auto [status, scores] = lookup(keyframe_);
    if (status != ViewStatus::kUnknown) {
      key_known_ = true;
      if (status == ViewStatus::kReady) key_ = *scores;
    }
  }
  // The views' chunks, whether or not the keyframe's own scores are in (a keyframe known
  // to be skipped needs none).
  bool views_done = false;
  while (!(key_known_ && !key_)) {
    std::vector<const ViewScores*> chunk;
    std::vector<io::SequenceFrame> views;
    size_t i = next_;
    int skipped = 0;
    bool blocked = false;
    for (; i < views_.size() && int(chunk.size()) < batch_; ++i) {
      const auto [status, scores] = lookup(views_[i].offset + keyframe_);
      if (status == ViewStatus::kUnknown) {
        blocked = true;
        break;
      }
      if (status == ViewStatus::kSkipped) {
        ++skipped;
        continue;
      }
      chunk.push_back(scores);
      views.push_back(views_[i]);
    }
    const bool full = int(chunk.size()) == batch_;
    const bool last = !blocked && i == views_.size() && views_final_;
    if (!full && !last) break;
    if (!chunk.empty()) fuse(chunk, views);
    skipped_views_ += skipped;
    next_ = i;
    if (last && next_ == views_.size()) {
      views_done = true;
      break;
    }
  }
  if (key_known_ && !key_) {  // skipped: nothing to fuse into (its views go unused)
    if (!views_final_) return false;
    next_ = views_.size();
    chunk_sums_.clear();
    return done_ = true;
  }
  if (!views_done || !key_) return false;
  // mvcnet-fuse's order: the keyframe's scores, then each chunk's sum.
  fused_ = key_->scores.clone();
  for (const auto& c : chunk_sums_) fused_ += c;
  chunk_sums_.clear();
  return done_ = true;
}

}  // namespace mvcnet::live
