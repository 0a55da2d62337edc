#include "mvcnet/data/multiview_batch.h"

namespace mvcnet::data {

namespace {
void expect(const torch::Tensor& t, const char* name, std::vector<int64_t> shape,
            torch::Dtype dtype) {
  TORCH_CHECK(t.defined(), "MultiViewBatch.", name, " is missing");
  TORCH_CHECK(t.sizes() == torch::IntArrayRef(shape), "MultiViewBatch.", name, " must have shape ",
              torch::IntArrayRef(shape), ", got ", t.sizes());
  TORCH_CHECK(t.scalar_type() == dtype, "MultiViewBatch.", name, " must have dtype ", dtype,
              ", got ", t.scalar_type());
}
}  // namespace

void MultiViewBatch::validate() const {
  TORCH_CHECK(key_rgb.defined() && key_rgb.dim() == 4, "MultiViewBatch.key_rgb must be [S,3,H,W]");
  const int64_t S = key_rgb.size(0), H = key_rgb.size(2), W = key_rgb.size(3);
  // float32, or float64 throughout (train.dtype).
  const auto real = key_rgb.scalar_type() == torch::kDouble ? torch::kDouble : torch::kFloat;
  expect(key_rgb, "key_rgb", {S, 3, H, W}, real);
  expect(key_depth, "key_depth", {S, 1, H, W}, real);
  expect(key_labels, "key_labels", {S, H, W}, torch::kLong);
  expect(key_K, "key_K", {S, 3, 3}, real);
  if (!frame_rgb.defined()) return;
  TORCH_CHECK(frame_rgb.dim() == 5, "MultiViewBatch.frame_rgb must be [S,F,3,H,W], got ",
              frame_rgb.sizes());
  const int64_t F = frame_rgb.size(1);
  expect(frame_rgb, "frame_rgb", {S, F, 3, H, W}, real);
  expect(frame_depth, "frame_depth", {S, F, 1, H, W}, real);
  expect(T_frame_key, "T_frame_key", {S, F, 4, 4}, real);
  expect(frame_K, "frame_K", {S, F, 3, 3}, real);
}

}  // namespace mvcnet::data
