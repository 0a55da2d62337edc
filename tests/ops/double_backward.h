// Second-order gradients (create_graph=True) of the ops: first-order gradients taken
// with create_graph, and a check of their derivatives against central differences in
// float64 (gradgradcheck along one random direction, as its fast mode does).
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

namespace mvcnet::test {

using OpOfInputs = std::function<torch::Tensor(const std::vector<torch::Tensor>&)>;

// d <op(inputs), grad_out> / d inputs (undefined where unused), with create_graph as asked.
inline std::vector<torch::Tensor> first_order_grads(const OpOfInputs& op,
                                                    const std::vector<torch::Tensor>& inputs,
                                                    const torch::Tensor& grad_out,
                                                    bool create_graph) {
  return torch::autograd::grad({op(inputs)}, inputs, {grad_out}, /*retain_graph=*/create_graph,
                               create_graph, /*allow_unused=*/true);
}

// First-order gradients under create_graph=True are those of a plain backward, bit for bit.
inline void expect_create_graph_gives_the_same_gradients(const OpOfInputs& op,
                                                         std::vector<torch::Tensor> inputs,
                                                         const torch::Tensor& grad_out) {
  for (auto& x : inputs) x = x.detach().clone().requires_grad_(true);
  const auto plain = first_order_grads(op, inputs, grad_out, false);
  const auto recorded = first_order_grads(op, inputs, grad_out, true);
  for (size_t i = 0; i < inputs.size(); ++i) {
    ASSERT_TRUE(plain[i].defined() && recorded[i].defined()) << "input " << i;
    EXPECT_TRUE(torch::equal(plain[i], recorded[i])) << "input " << i;
  }
}

// With S(x, g) = sum_i <d <op(x), g> / d x_i, w_i> for random g and w (float64): its
// derivatives w.r.t. every x_i and g through the recorded first-order graph equal
// central differences of S.
inline void expect_gradgrad_matches_finite_differences(const OpOfInputs& op,
                                                       std::vector<torch::Tensor> inputs,
                                                       uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  for (auto& x : inputs) x = x.detach().clone();
  const auto out = op(inputs);
  auto grad_out = torch::randn(out.sizes(), gen, torch::kDouble);
  std::vector<torch::Tensor> w;
  for (const auto& x : inputs) w.push_back(torch::randn(x.sizes(), gen, torch::kDouble));
  const auto S = [&](const std::vector<torch::Tensor>& xs, const torch::Tensor& g,
                     bool create_graph) {
    const auto grads = first_order_grads(op, xs, g, create_graph);
    auto s = torch::zeros({}, torch::kDouble);
    for (size_t i = 0; i < xs.size(); ++i)
      if (grads[i].defined()) s = s + (grads[i] * w[i]).sum();
    return s;
  };
  std::vector<torch::Tensor> leaves;
  for (const auto& x : inputs) leaves.push_back(x.clone().requires_grad_(true));
  const auto g_leaf = grad_out.clone().requires_grad_(true);
  const auto s = S(leaves, g_leaf, true);
  ASSERT_TRUE(s.requires_grad()) << "the first-order gradients came back detached";
  auto wrt = leaves;
  wrt.push_back(g_leaf);
  const auto analytic = torch::autograd::grad({s}, wrt, {}, false, false, /*allow_unused=*/true);
  const double eps = 1e-6;
  for (size_t k = 0; k < wrt.size(); ++k) {
    const bool is_g = k == inputs.size();
    auto xs = inputs;
    auto g = grad_out.clone();
    if (!is_g) xs[k] = xs[k].clone();
    auto flat = (is_g ? g : xs[k]).view(-1);  // perturbed in place
    auto numeric = torch::zeros_like(flat);
    const auto S_plain = [&] {
      std::vector<torch::Tensor> ls;
      for (const auto& xi : xs) ls.push_back(xi.clone().requires_grad_(true));
      return S(ls, g, false).item<double>();
    };
    for (int64_t i = 0; i < flat.numel(); ++i) {
      const double x0 = flat[i].item<double>();
      flat[i] = x0 + eps;
      const double sp = S_plain();
      flat[i] = x0 - eps;
      const double sm = S_plain();
      flat[i] = x0;
      numeric[i] = (sp - sm) / (2 * eps);
    }
    const auto a = analytic[k].defined() ? analytic[k].reshape(-1) : torch::zeros_like(numeric);
    EXPECT_TRUE(torch::allclose(a, numeric, 1e-6, 1e-6))
        << (is_g ? std::string("grad_out") : "input " + std::to_string(k)) << ": max error "
        << (a - numeric).abs().max().item<double>();
  }
}

// fn() throws an error whose message contains every one of `parts`.
template <class Fn>
void expect_error_naming(Fn&& fn, const std::vector<std::string>& parts) {
  try {
    fn();
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    for (const auto& part : parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << part << "' not in: " << e.what();
  }
}

}  // namespace mvcnet::test
