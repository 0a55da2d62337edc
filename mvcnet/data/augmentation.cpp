#include "mvcnet/data/augmentation.h"

#include <cmath>

#include "mvcnet/data/synth/random.h"

namespace mvcnet::data {
namespace F = torch::nn::functional;

View augment(const View& v, const AugmentOptions& o, uint64_t seed) {
  synth::Rng rng(synth::mix64(seed) ^ 0x3c6ef372fe94f82bULL);
  const int64_t H = v.rgb.size(1), W = v.rgb.size(2);
  const double s = rng.uniform(o.scale_min, o.scale_max);
  const int64_t h = std::max<int64_t>(1, std::lround(H * s)),
                w = std::max<int64_t>(1, std::lround(W * s));
  auto resize = [&](const torch::Tensor& t, bool nearest) {
    auto x = t.unsqueeze(0).to(torch::kFloat);
    auto opts = F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w});
    // Depth and labels: the pixel-centre nearest rule (data::resize_nearest's, and the K
    // update below); torch's kNearest takes the top-left source pixel instead.
    opts =
        nearest ? opts.mode(torch::kNearestExact) : opts.mode(torch::kBicubic).align_corners(false);
    return F::interpolate(x, opts).squeeze(0);
  };
  auto rgb = resize(v.rgb, false).clamp(0, 1);
  auto depth = resize(v.depth, true);
  auto labels = v.labels.defined() ? resize(v.labels.unsqueeze(0), true).squeeze(0).to(torch::kLong)
                                   : torch::Tensor();
  // Crop (or pad) back to H x W at a random offset.
  const int64_t oy =
      h >= H ? int64_t(rng.uniform() * (h - H + 1)) : -int64_t(rng.uniform() * (H - h + 1));
  const int64_t ox =
      w >= W ? int64_t(rng.uniform() * (w - W + 1)) : -int64_t(rng.uniform() * (W - w + 1));
  auto place = [&](const torch::Tensor& t, double fill) {
    auto out = torch::full(
        t.dim() == 3 ? std::vector<int64_t>{t.size(0), H, W} : std::vector<int64_t>{H, W}, fill,
        t.options());
    const int64_t y0 = std::max<int64_t>(0, oy), x0 = std::max<int64_t>(0, ox);
    const int64_t dy = std::max<int64_t>(0, -oy), dx = std::max<int64_t>(0, -ox);
    const int64_t ch = std::min(H - dy, h - y0), cw = std::min(W - dx, w - x0);
    out.narrow(-2, dy, ch).narrow(-1, dx, cw).copy_(t.narrow(-2, y0, ch).narrow(-1, x0, cw));
    return out;
  };
  View out;
  out.rgb = place(rgb, 0.0);
  out.depth = place(depth, 0.0);
  if (labels.defined()) out.labels = place(labels, 0.0);
  auto K = v.K.clone();
  K[0][0] = K[0][0] * (double(w) / W);
  K[1][1] = K[1][1] * (double(h) / H);
  K[0][2] = (K[0][2] + 0.5) * (double(w) / W) - 0.5 - double(ox);
  K[1][2] = (K[1][2] + 0.5) * (double(h) / H) - 0.5 - double(oy);
  if (o.mirror && rng.chance(0.5)) {
    out.rgb = out.rgb.flip({2});
    out.depth = out.depth.flip({2});
    if (out.labels.defined()) out.labels = out.labels.flip({1});
    K[0][2] = double(W - 1) - K[0][2].item<double>();
  }
  out.K = K;
  return out;
}

}  // namespace mvcnet::data
