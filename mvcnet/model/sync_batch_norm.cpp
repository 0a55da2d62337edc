#include "mvcnet/model/sync_batch_norm.h"

#include <torch/autograd.h>

namespace mvcnet::model {
namespace {

torch::Tensor per_channel(const torch::Tensor& v) { return v.view({1, -1, 1, 1}); }

// Inputs: x, weight, bias; the replicas travel as a pointer in saved_data. The
// element-wise passes are ATen's fused batch-norm kernels in inference form, fed the
// global statistics; only the reductions and the correction of the input gradient are
// written out here.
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
    const auto N = stats.slice(0, 2 * C);
    const auto global_mean = stats.slice(0, 0, C) / N;
    const auto global_var = (stats.slice(0, C, 2 * C) / N - global_mean * global_mean).clamp_min(0);
    const double eps = bn.options.eps();
    const auto mean_x = global_mean.to(x.scalar_type()), var_x = global_var.to(x.scalar_type());
    {
      torch::NoGradGuard no_grad;
      if (bn.options.track_running_stats()) {
        bn.num_batches_tracked.add_(1);
        const double m = bn.options.momentum().has_value()
                             ? *bn.options.momentum()
                             : 1.0 / double(bn.num_batches_tracked.item<int64_t>());
        const auto unbiased = global_var * N / (N - 1).clamp_min(1);
        bn.running_mean.mul_(1 - m).add_(global_mean.to(bn.running_mean.scalar_type()), m);
        bn.running_var.mul_(1 - m).add_(unbiased.to(bn.running_var.scalar_type()), m);
      }
    }
    ctx->save_for_backward({x, weight, mean_x, var_x, N});
    ctx->saved_data["replicas"] = int64_t(reinterpret_cast<intptr_t>(replicas));
    ctx->saved_data["eps"] = eps;
    return std::get<0>(at::native_batch_norm(x, weight, bias, mean_x, var_x, /*training=*/false,
                                             /*momentum=*/0, eps));
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &x = saved[0], &weight = saved[1], &mean = saved[2], &var = saved[3], &N = saved[4];
    auto* replicas = reinterpret_cast<ReplicaGroup*>(ctx->saved_data["replicas"].toInt());
    const double eps = ctx->saved_data["eps"].toDouble();
    const auto dy = grads[0].contiguous(x.suggest_memory_format());
    const int64_t C = x.size(1);
    // With fixed statistics: dx0 = w invstd dy, and this replica's sums
    // sum(dy xhat) and sum(dy), its share of the weight's and bias's gradients.
    auto [dx0, sum_dy_xhat, sum_dy] = at::native_batch_norm_backward(
        dy, x, weight, mean, var, {}, {}, /*train=*/false, eps, {true, true, true});
    // The statistics' part needs those sums over all replicas:
    // dx = dx0 - w invstd (mean(dy) + xhat mean(dy xhat)) = dx0 + a x + b per channel.
    auto g = torch::cat({sum_dy, sum_dy_xhat}).to(torch::kDouble);
    replicas->sum(g);
    const auto mean_dy = g.slice(0, 0, C) / N, mean_dy_xhat = g.slice(0, C, 2 * C) / N;
    const auto invstd = (var.to(torch::kDouble) + eps).rsqrt();
    const auto w = weight.defined() ? weight.to(torch::kDouble) : torch::ones_like(invstd);
    const auto a = -w * invstd * invstd * mean_dy_xhat;
    const auto b = -w * invstd * mean_dy - a * mean.to(torch::kDouble);
    auto dx = dx0.addcmul_(x, per_channel(a.to(x.scalar_type())))
                  .add_(per_channel(b.to(x.scalar_type())));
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
