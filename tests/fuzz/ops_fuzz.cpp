// The five custom ops on fuzzed shapes (0 and 1 included), strides (transposed and
// stepped views), dtypes and values (NaN, inf, huge), and fuzzed grids and factors: the
// CPU kernels never crash, refuse exactly what the composite (stock ATen) path refuses,
// and agree with it, forward and backward.
#include <fuzzer/FuzzedDataProvider.h>

#include <ATen/ATen.h>
#include <torch/autograd.h>

#include <limits>
#include <string>

#include "fuzz_files.h"
#include "mvcnet_ops/composite_on_cpu.h"
#include "mvcnet_ops/ops.h"

namespace {

using at::Tensor;

// Values a tensor is filled with: mostly ordinary, some special.
double value(FuzzedDataProvider& in, double lo, double hi) {
  switch (in.ConsumeIntegralInRange<int>(0, 15)) {
    case 0:
      return std::numeric_limits<double>::quiet_NaN();
    case 1:
      return std::numeric_limits<double>::infinity();
    case 2:
      return -std::numeric_limits<double>::infinity();
    case 3:
      return in.ConsumeBool() ? 1e30 : -1e30;
    case 4:
      return 0.0;
    default:
      return in.ConsumeFloatingPointInRange(lo, hi);
  }
}

// A tensor of `sizes`, possibly a non-contiguous view (a stepped slice of a larger one,
// or the transpose of a transposed copy) holding the same values.
Tensor tensor(FuzzedDataProvider& in, std::vector<int64_t> sizes, at::ScalarType type, double lo,
              double hi) {
  int64_t n = 1;
  for (auto s : sizes) n *= s;
  std::vector<double> v(static_cast<size_t>(n));
  for (auto& x : v) x = value(in, lo, hi);
  Tensor t = at::tensor(v, at::kDouble).view(sizes).to(type);
  switch (in.ConsumeIntegralInRange<int>(0, 2)) {
    case 1: {  // stepped: every other element of a twice-as-large last dimension
      if (sizes.empty()) break;
      auto big = sizes;
      big.back() *= 2;
      Tensor b = at::zeros(big, t.options());
      b.slice(-1, 0, big.back(), 2).copy_(t);
      t = b.slice(-1, 0, big.back(), 2);
      break;
    }
    case 2:
      if (sizes.size() >= 2) t = t.transpose(0, 1).contiguous().transpose(0, 1);
      break;
    default:
      break;
  }
  return t;
}

Tensor mask(FuzzedDataProvider& in, std::vector<int64_t> sizes) {
  int64_t n = 1;
  for (auto s : sizes) n *= s;
  std::vector<int64_t> v(static_cast<size_t>(n));
  for (auto& x : v) x = in.ConsumeIntegralInRange<int>(0, 4) != 0;
  return at::tensor(v, at::kLong).view(sizes).to(at::kBool);
}

struct Outcome {
  bool refused = false;
  std::string error;
  std::vector<Tensor> values;
};

template <class F>
Outcome run(bool composite, F f) {
  mvcnet::ops::set_composite_on_cpu(composite);
  Outcome o;
  try {
    o.values = f();
  } catch (const c10::Error& e) {
    o.refused = true;
    o.error = e.what_without_backtrace();
  }
  mvcnet::ops::set_composite_on_cpu(false);
  return o;
}

// With `finite_only`, outputs are compared where both are finite: on a source holding
// infinities the lerp form of bilinear interpolation (a + f (b - a), the kernels') and the
// weighted sum (grid_sampler's) give different infinities and NaNs, each the IEEE result
// of its formula.
void expect_same(const char* op, const Outcome& kernel, const Outcome& composite, double tol,
                 bool finite_only = false) {
  if (kernel.refused != composite.refused)
    mvcnet::fuzz::finding(std::string(op) + ": the CPU kernel " +
                          (kernel.refused ? "refused (" + kernel.error + ")" : "accepted") +
                          ", the composite path " +
                          (composite.refused ? "refused (" + composite.error + ")" : "accepted"));
  if (kernel.refused) return;
  for (size_t i = 0; i < kernel.values.size(); ++i) {
    const Tensor a = kernel.values[i], b = composite.values[i];
    if (!a.defined() && !b.defined()) continue;
    if (a.defined() != b.defined() || a.sizes() != b.sizes() || a.scalar_type() != b.scalar_type())
      mvcnet::fuzz::finding(std::string(op) + ": output " + std::to_string(i) +
                            " differs in shape or dtype");
    if (a.is_floating_point()) {
      const Tensor both = at::isfinite(a) & at::isfinite(b);
      if (finite_only ? !at::allclose(a.masked_select(both), b.masked_select(both), tol, tol)
                      : !at::allclose(a, b, tol, tol, /*equal_nan=*/true))
        mvcnet::fuzz::finding(
            std::string(op) + ": output " + std::to_string(i) + " differs: max |diff| " +
            std::to_string((a - b).abs().nan_to_num(0, 0, 0).max().item<double>()));
    } else if (!at::equal(a, b)) {
      mvcnet::fuzz::finding(std::string(op) + ": output " + std::to_string(i) + " differs");
    }
  }
}

std::vector<Tensor> with_grads(const std::vector<Tensor>& outputs,
                               const std::vector<Tensor>& inputs, const Tensor& weight_seed) {
  std::vector<Tensor> all = outputs;
  Tensor total;
  for (const auto& o : outputs)
    if (o.defined() && o.requires_grad()) {
      const Tensor w = at::ones_like(o) * weight_seed;
      total = total.defined() ? total + (o * w).sum() : (o * w).sum();
    }
  if (!total.defined()) return all;
  const auto grads =
      torch::autograd::grad({total}, inputs, {}, false, false, /*allow_unused=*/true);
  all.insert(all.end(), grads.begin(), grads.end());
  return all;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  const auto type = in.ConsumeBool() ? at::kFloat : at::kDouble;
  const double tol = type == at::kFloat ? 1e-4 : 1e-9;
  auto dim = [&](int hi) { return int64_t(in.ConsumeIntegralInRange<int>(0, hi)); };
  const Tensor weight = at::tensor(1.0 + 0.5 * in.ConsumeProbability<double>(), type);
  switch (in.ConsumeIntegralInRange<int>(0, 4)) {
    case 0: {  // warp_bilinear
      const int64_t B = dim(2), C = dim(3), Hs = dim(5), Ws = dim(5), H = dim(5), W = dim(5);
      const Tensor src = tensor(in, {B, C, Hs, Ws}, type, -10, 10);
      const Tensor grid = tensor(in, {B, H, W, 2}, type, -1.5, 1.5);
      const Tensor valid = mask(in, {B, H, W});
      auto f = [&] {
        const Tensor s = src.detach().clone().requires_grad_(),
                     g = grid.detach().clone().requires_grad_();
        return with_grads({mvcnet::ops::warp_bilinear(s, g, valid)}, {s, g}, weight);
      };
      // The gradient w.r.t. the grid is not defined at NaN/inf coordinates or taps.
      Outcome kernel = run(false, f), composite = run(true, f);
      const bool finite =
          at::isfinite(src).all().item<bool>() && at::isfinite(grid).all().item<bool>();
      if (!finite)
        kernel.values.resize(std::min<size_t>(kernel.values.size(), 2)),
            composite.values.resize(std::min<size_t>(composite.values.size(), 2));
      expect_same("warp_bilinear", kernel, composite, tol, !at::isfinite(src).all().item<bool>());
      break;
    }
    case 1: {  // pool_grid
      const int64_t B = dim(2), H = dim(9), W = dim(9);
      const int64_t f = in.ConsumeBool() ? dim(5) : in.ConsumeIntegral<int64_t>();
      const Tensor grid = tensor(in, {B, H, W, 2}, type, -1.5, 1.5);
      const Tensor valid = mask(in, {B, H, W});
      auto fn = [&] {
        const Tensor g = grid.detach().clone().requires_grad_();
        auto [coarse, coarse_valid] = mvcnet::ops::pool_grid(g, valid, f);
        return with_grads({coarse, coarse_valid}, {g}, weight);
      };
      expect_same("pool_grid", run(false, fn), run(true, fn), tol);
      break;
    }
    case 2: {  // view_max_pool
      const int64_t V = dim(4), B = dim(2), C = dim(3), H = dim(4), W = dim(4);
      const Tensor feats = tensor(in, {V, B, C, H, W}, type, -5, 5);
      const Tensor valid = mask(in, {V, B, H, W});
      auto fn = [&] {
        const Tensor x = feats.detach().clone().requires_grad_();
        auto [pooled, index] = mvcnet::ops::view_max_pool(x, valid);
        return with_grads({pooled, index}, {x}, weight);
      };
      expect_same("view_max_pool", run(false, fn), run(true, fn), tol);
      break;
    }
    case 3: {  // stochastic_label_pool
      const int64_t B = dim(2), H = dim(9), W = dim(9);
      const int64_t f = in.ConsumeBool() ? dim(5) : in.ConsumeIntegral<int64_t>();
      const int64_t void_label = dim(3), seed = in.ConsumeIntegralInRange<int64_t>(-2, 1000);
      std::vector<int64_t> v(size_t(B * H * W));
      for (auto& x : v) x = dim(4);
      const Tensor labels = at::tensor(v, at::kLong).view({B, H, W});
      auto fn = [&] {
        return std::vector<Tensor>{
            mvcnet::ops::stochastic_label_pool(labels, f, void_label, seed < 0 ? 0 : seed)};
      };
      expect_same("stochastic_label_pool", run(false, fn), run(true, fn), 0);
      break;
    }
    default: {  // depth_warp_grid
      const int64_t B = dim(2), H = dim(5), W = dim(5), Hs = dim(5), Ws = dim(5);
      const Tensor depth = tensor(in, {B, 1, H, W}, type, 0, 6);
      Tensor T = at::eye(4, type).repeat({B, 1, 1});
      if (B > 0) {
        T.slice(1, 0, 3).select(2, 3).copy_(tensor(in, {B, 3}, type, -0.5, 0.5));
        const double a = in.ConsumeFloatingPointInRange(-0.3, 0.3);
        T.select(1, 0).select(1, 0).fill_(std::cos(a));
        T.select(1, 0).select(1, 1).fill_(-std::sin(a));
        T.select(1, 1).select(1, 0).fill_(std::sin(a));
        T.select(1, 1).select(1, 1).fill_(std::cos(a));
      }
      const Tensor K = at::tensor({value(in, 1, 100), 0.0, value(in, -5, 10), 0.0,
                                   value(in, 1, 100), value(in, -5, 10), 0.0, 0.0, 1.0},
                                  at::kDouble)
                           .view({3, 3})
                           .to(type)
                           .repeat({B, 1, 1});
      const bool occlusion = in.ConsumeBool();
      const Tensor depth_src = tensor(in, {B, 1, Hs, Ws}, type, 0, 6);
      const double tol_occ = in.ConsumeFloatingPointInRange(0.0, 0.2);
      auto fn = [&] {
        auto [grid, valid] = mvcnet::ops::depth_warp_grid(
            depth, T, K, K, Hs, Ws, occlusion ? c10::optional<Tensor>(depth_src) : c10::nullopt,
            tol_occ);
        return std::vector<Tensor>{grid, valid};
      };
      expect_same("depth_warp_grid", run(false, fn), run(true, fn), tol);
      break;
    }
  }
  return 0;
}
