#include "mvcnet/model/sync_batch_norm.h"

#include <torch/autograd.h>

namespace mvcnet::model {
namespace {

torch::Tensor per_channel(const torch::Tensor& v) { return v.view({1, -1, 1, 1}); }

// Inputs: x, weight, bias; the replicas travel as a pointer in saved_data.
struct SyncBatchNormFunction : torch::autograd::Function<SyncBatchNormFunction> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight, const torch::Tensor& bias,
                               ReplicaGroup* replicas, torch::nn::BatchNorm2dImpl* norm) {
    auto& bn = *norm;
    const int64_t C = x.size(1);
    // Local mean and biased variance, combined across replicas in double as
    // sum n_r*mean_r and sum n_r*(var_r + mean_r^2), with the count.
    auto [var, mean] = torch::var_mean(x, {0, 2, 3}, /*unbiased=*/false);
    const double n = double(x.numel() / C);
    auto mean_d = mean.to(torch::kDouble), var_d = var.to(torch::kDouble);
    auto stats = torch::cat(
        {mean_d * n, (var_d + mean_d * mean_d) * n, torch::full({1}, n, mean_d.options())});
    replicas->sum(stats);
    const double N = stats[2 * C].item<double>();
    auto global_mean = stats.slice(0, 0, C) / N;
    auto global_var = (stats.slice(0, C, 2 * C) / N - global_mean * global_mean).clamp_min(0);
    const double eps = bn.options.eps();
    auto invstd = (global_var + eps).rsqrt().to(x.scalar_type());
    auto mean_x = global_mean.to(x.scalar_type());
    {
      torch::NoGradGuard no_grad;
      if (bn.options.track_running_stats()) {
        bn.num_batches_tracked.add_(1);
        const double m = bn.options.momentum().has_value()
                             ? *bn.options.momentum()
                             : 1.0 / double(bn.num_batches_tracked.item<int64_t>());
        const auto unbiased = global_var * (N / std::max(N - 1, 1.0));
        bn.running_mean.mul_(1 - m).add_(global_mean.to(bn.running_mean.scalar_type()), m);
        bn.running_var.mul_(1 - m).add_(unbiased.to(bn.running_var.scalar_type()), m);
      }
    }
    ctx->save_for_backward({x, weight, mean_x, invstd});
    ctx->saved_data["replicas"] = int64_t(reinterpret_cast<intptr_t>(replicas));
    ctx->saved_data["N"] = N;
    auto y = (x - per_channel(mean_x)) * per_channel(invstd);
    if (weight.defined()) y = y * per_channel(weight) + per_channel(bias);
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &x = saved[0], &weight = saved[1], &mean = saved[2], &invstd = saved[3];
    auto* replicas = reinterpret_cast<ReplicaGroup*>(ctx->saved_data["replicas"].toInt());
    const double N = ctx->saved_data["N"].toDouble();
    const auto& dy = grads[0];
    const int64_t C = x.size(1);
    const auto xhat = (x - per_channel(mean)) * per_channel(invstd);
    // This replica's share of the parameters' gradients (the gradient averaging of the
    // data-parallel run combines them); the input's needs the sums over all replicas.
    const auto sum_dy = dy.sum({0, 2, 3});
    const auto sum_dy_xhat = (dy * xhat).sum({0, 2, 3});
    auto g = torch::cat({sum_dy, sum_dy_xhat}).to(torch::kDouble);
    replicas->sum(g);
    const auto mean_dy = (g.slice(0, 0, C) / N).to(x.scalar_type());
    const auto mean_dy_xhat = (g.slice(0, C, 2 * C) / N).to(x.scalar_type());
    auto scale = weight.defined() ? invstd * weight : invstd;
    auto dx = per_channel(scale) * (dy - per_channel(mean_dy) - xhat * per_channel(mean_dy_xhat));
    return {dx, weight.defined() ? sum_dy_xhat : torch::Tensor(),
            weight.defined() ? sum_dy : torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor sync_batch_norm(const torch::Tensor& x, torch::nn::BatchNorm2dImpl& bn,
                              ReplicaGroup& replicas) {
  TORCH_CHECK(x.dim() == 4, "sync_batch_norm: expected [N,C,H,W], got ", x.sizes());
  TORCH_CHECK(x.size(1) == bn.options.num_features(), "sync_batch_norm: ", x.size(1),
              " channels, the BatchNorm2d has ", bn.options.num_features());
  return SyncBatchNormFunction::apply(x, bn.options.affine() ? bn.weight : torch::Tensor(),
                                      bn.options.affine() ? bn.bias : torch::Tensor(), &replicas,
                                      &bn);
}

}  // namespace mvcnet::model
