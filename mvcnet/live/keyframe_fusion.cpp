#include "mvcnet/live/keyframe_fusion.h"

#include <stdexcept>

#include "mvcnet/geometry/se3.h"
#include "mvcnet/model/bayesian_fusion.h"

namespace mvcnet::live {

at::Tensor frame_key_pose(const Eigen::Matrix4d& T_key_frame) {
  const Eigen::Matrix<float, 4, 4, Eigen::RowMajor> m =
      geometry::rigid_inverse(T_key_frame).cast<float>();
  return at::from_blob(const_cast<float*>(m.data()), {4, 4}, at::kFloat).clone();
}

KeyframeFusion::KeyframeFusion(int keyframe, at::Tensor K, double occlusion_tol, int batch)
    : keyframe_(keyframe), K_(std::move(K)), occlusion_tol_(occlusion_tol), batch_(batch) {
  if (batch < 1) throw std::invalid_argument("KeyframeFusion: batch must be at least 1");
}

void KeyframeFusion::add_view(const io::SequenceFrame& view) {
  if (views_final_) throw std::logic_error("KeyframeFusion::add_view after views_final");
  if (!views_.empty() && view.offset <= views_.back().offset)
    throw std::logic_error("KeyframeFusion::add_view: views must come in offset order");
  views_.push_back(view);
}

void KeyframeFusion::fuse(const std::vector<const ViewScores*>& chunk,
                          const std::vector<io::SequenceFrame>& views) {
  std::vector<at::Tensor> scores, depth, T;
  for (size_t i = 0; i < chunk.size(); ++i) {
    scores.push_back(chunk[i]->scores);
    depth.push_back(chunk[i]->depth);
    T.push_back(frame_key_pose(views[i].T_key_frame));
  }
  const auto device = key_->scores.device();
  fused_ += model::warped_score_sum(at::cat(scores), key_->depth, at::cat(depth),
                                    at::stack(T).to(device), K_, occlusion_tol_);
  fused_views_.insert(fused_views_.end(), views.begin(), views.end());
}

bool KeyframeFusion::advance(const ScoresLookup& lookup) {
  if (!key_known_) {
    const auto [status, scores] = lookup(keyframe_);
    if (status == ViewStatus::kUnknown) return false;
    key_known_ = true;
    if (status == ViewStatus::kReady) {
      key_ = *scores;
      fused_ = key_->scores.clone();
    }
  }
  // Without the keyframe's own scores there is nothing to fuse into: its views are moot.
  if (!key_) {
    skipped_views_ += int(views_.size() - next_);
    next_ = views_.size();
    return views_final_;
  }
  while (true) {
    // The next chunk: up to batch_ ready views from next_, skipping skipped ones.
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
    if (!full && !last) return false;
    if (!chunk.empty()) fuse(chunk, views);
    skipped_views_ += skipped;
    next_ = i;
    if (last && next_ == views_.size()) return true;
  }
}

}  // namespace mvcnet::live
