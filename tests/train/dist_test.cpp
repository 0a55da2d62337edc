// The pieces of data-parallel training, with ranks as threads of this process: the
// environment contract, the world's collectives and its errors, gradient averaging,
// the replica check and synchronised batch norm (against stock BatchNorm2d on the whole
// batch).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <chrono>
#include <cstdlib>
#include <mutex>

#include "dist_fixture.h"
#include "mvcnet/dist/environment.h"
#include "mvcnet/dist/gradient_buckets.h"
#include "mvcnet/dist/launcher.h"
#include "mvcnet/dist/replica_check.h"
#include "mvcnet/model/sync_batch_norm.h"

namespace mvcnet::test {
namespace {

using Vars = std::map<std::string, std::string>;

// The torchrun variables set to `vars` for a scope, and unset after it.
struct ScopedEnv {
  explicit ScopedEnv(const Vars& vars) {
    clear();
    for (const auto& [k, v] : vars) ::setenv(k.c_str(), v.c_str(), 1);
  }
  ~ScopedEnv() { clear(); }
  static void clear() {
    for (const char* v : {"RANK", "WORLD_SIZE", "LOCAL_RANK", "LOCAL_WORLD_SIZE", "MASTER_ADDR",
                          "MASTER_PORT", "TORCHELASTIC_USE_AGENT_STORE"})
      ::unsetenv(v);
  }
};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Environment, ReadsTheTorchrunContractAndNamesBadVariables) {
  {
    ScopedEnv e(Vars{});
    const auto env = dist::read_environment();
    EXPECT_FALSE(env.distributed());
    EXPECT_EQ(env.rank, 0);
  }
  {
    ScopedEnv e(Vars{{"RANK", "1"},
                     {"WORLD_SIZE", "4"},
                     {"LOCAL_RANK", "1"},
                     {"LOCAL_WORLD_SIZE", "2"},
                     {"MASTER_ADDR", "node7"},
                     {"MASTER_PORT", "1234"},
                     {"TORCHELASTIC_USE_AGENT_STORE", "True"}});
    const auto env = dist::read_environment();
    EXPECT_TRUE(env.distributed());
    EXPECT_EQ(env.rank, 1);
    EXPECT_EQ(env.world_size, 4);
    EXPECT_EQ(env.local_world_size, 2);
    EXPECT_EQ(env.master_addr, "node7");
    EXPECT_EQ(env.master_port, 1234);
    EXPECT_TRUE(env.agent_store);
    EXPECT_EQ(dist::threads_per_process(3, env), 3);
    EXPECT_GE(dist::threads_per_process(0, env), 1);
  }
  {
    ScopedEnv e(Vars{{"RANK", "2"}, {"WORLD_SIZE", "2"}});
    EXPECT_NE(error_of([] { dist::read_environment(); }).find("RANK='2'"), std::string::npos);
  }
  {
    ScopedEnv e(Vars{{"RANK", "0"}});
    EXPECT_NE(error_of([] { dist::read_environment(); }).find("WORLD_SIZE is not"),
              std::string::npos);
  }
  {
    ScopedEnv e(Vars{{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "70000"}});
    EXPECT_NE(error_of([] { dist::read_environment(); }).find("MASTER_PORT='70000'"),
              std::string::npos);
  }
}

TEST(Launcher, TheRanksRunTheCommandLineWithoutTheLauncherOption) {
  const char* argv[] = {"mvcnet-train", "--config", "a.yaml", "--nproc", "2",
                        "--nproc=3",    "--resume"};
  EXPECT_EQ(dist::arguments_without(7, const_cast<char**>(argv), "--nproc"),
            (std::vector<std::string>{"--config", "a.yaml", "--resume"}));
}

TEST(World, CollectivesSumBroadcastGatherAndAgree) {
  on_ranks(3, [](dist::World& w) {
    auto t = torch::full({5}, double(w.rank() + 1), torch::kDouble);
    w.sum(t);
    EXPECT_TRUE(torch::equal(t, torch::full({5}, 6.0, torch::kDouble)));
    std::vector<torch::Tensor> b{torch::full({2, 2}, float(w.rank())),
                                 torch::full({3}, int64_t(10 + w.rank()), torch::kLong)};
    w.broadcast(b, 1);
    EXPECT_TRUE(torch::equal(b[0], torch::full({2, 2}, 1.0f)));
    EXPECT_TRUE(torch::equal(b[1], torch::full({3}, int64_t(11), torch::kLong)));
    EXPECT_EQ(w.all_gather("r" + std::to_string(w.rank())),
              (std::vector<std::string>{"r0", "r1", "r2"}));
    EXPECT_NO_THROW(w.agree("a quiet phase", ""));
    const std::string e = error_of([&] { w.agree("loading", w.rank() == 2 ? "disk full" : ""); });
    if (w.rank() == 2)
      EXPECT_EQ(e, "disk full");
    else
      EXPECT_EQ(e, "rank 2 failed while loading: disk full");
  });
}

TEST(World, AMismatchedWorldSizeIsNamed) {
  const auto server = serve_store();
  std::string errors[2];
  std::vector<std::thread> ranks;
  for (int r = 0; r < 2; ++r)
    ranks.emplace_back([&, r] {
      dist::Environment env;
      env.rank = r;
      env.world_size = r == 0 ? 2 : 3;  // rank 1 believes in a third rank
      env.master_port = server->getPort();
      env.agent_store = true;
      errors[r] = error_of([&] { dist::World::join(env, {"gloo", 5}); });
    });
  for (auto& t : ranks) t.join();
  EXPECT_NE(errors[0].find("rank 0: WORLD_SIZE=2 but rank 1 has WORLD_SIZE=3"), std::string::npos)
      << errors[0];
  EXPECT_NE(errors[1].find("WORLD_SIZE=3 but rank 0 has WORLD_SIZE=2"), std::string::npos)
      << errors[1];
}

TEST(World, AnUnreachableStoreFailsWithinTheTimeoutNamingIt) {
  dist::Environment env;
  env.rank = 1;
  env.world_size = 2;
  env.master_port = free_port();  // nobody serves it
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of([&] { dist::World::join(env, {"gloo", 2}); });
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(e.find("cannot reach the rendezvous store at MASTER_ADDR=127.0.0.1 MASTER_PORT=" +
                   std::to_string(env.master_port)),
            std::string::npos)
      << e;
  EXPECT_LT(s, 30);
}

TEST(World, APortInUseIsNamed) {
  const auto taken = serve_store();
  dist::Environment env;
  env.world_size = 2;
  env.master_port = taken->getPort();
  const std::string e = error_of([&] { dist::World::join(env, {"gloo", 2}); });
  EXPECT_NE(e.find("rank 0: cannot serve the rendezvous store at MASTER_ADDR=127.0.0.1 "
                   "MASTER_PORT=" +
                   std::to_string(env.master_port)),
            std::string::npos)
      << e;
}

TEST(World, BackendsAreResolvedForTheDevice) {
  EXPECT_EQ(dist::resolve_backend("auto", torch::kCPU), "gloo");
  EXPECT_EQ(dist::resolve_backend("gloo", torch::kCPU), "gloo");
  EXPECT_THROW(dist::resolve_backend("mpi", torch::kCPU), std::invalid_argument);
  EXPECT_THROW(dist::resolve_backend("nccl", torch::kCPU), std::invalid_argument);
}

TEST(GradientBuckets, EveryGradientIsTheMeanOverTheRanks) {
  on_ranks(2, [](dist::World& w) {
    // Three parameters, one without a gradient on rank 0; buckets of 40 bytes.
    std::vector<torch::Tensor> params{torch::zeros({3, 4}, torch::requires_grad()),
                                      torch::zeros({7}, torch::requires_grad()),
                                      torch::zeros({2, 2}, torch::requires_grad())};
    const double r = double(w.rank());
    params[0].mutable_grad() = torch::full({3, 4}, 1.0 + r);
    params[1].mutable_grad() = torch::arange(7, torch::kFloat) * (r + 1);
    if (w.rank() == 1) params[2].mutable_grad() = torch::full({2, 2}, 4.0f);
    dist::GradientBuckets buckets(params, std::shared_ptr<dist::World>(&w, [](dist::World*) {}),
                                  40);
    EXPECT_EQ(buckets.buckets(), 2);  // {p2, p1} reach 44 bytes, then {p0}
    EXPECT_EQ(buckets.bytes(), (12 + 7 + 4) * 4);
    buckets.average();
    EXPECT_TRUE(torch::allclose(params[0].grad(), torch::full({3, 4}, 1.5f)));
    EXPECT_TRUE(torch::allclose(params[1].grad(), torch::arange(7, torch::kFloat) * 1.5));
    EXPECT_TRUE(torch::allclose(params[2].grad(), torch::full({2, 2}, 2.0f)));
  });
}

TEST(ReplicaCheck, IdenticalReplicasPassAndADifferingBitIsNamed) {
  on_ranks(2, [](dist::World& w) {
    auto a = torch::arange(10, torch::kFloat), b = torch::ones({3});
    EXPECT_NO_THROW(dist::check_replicas_identical(w, {{"a", a}, {"b", b}}, "here"));
    if (w.rank() == 1) b[2] = std::nextafter(1.0f, 2.0f);
    const std::string e = error_of([&] {
      dist::check_replicas_identical(w, {{"a", a}, {"b", b}}, "at the end");
    });
    EXPECT_NE(e.find("at the end: the replicas differ: rank 1's tensor 'b'"), std::string::npos)
        << e;
  });
  EXPECT_NE(dist::digest(torch::zeros({4})), dist::digest(torch::zeros({2, 2})));
  EXPECT_NE(dist::digest(torch::zeros({4})), dist::digest(torch::zeros({4}, torch::kInt)));
}

class WorldReplicas : public model::ReplicaGroup {
 public:
  explicit WorldReplicas(dist::World& w) : w_(w) {}
  int64_t size() const override { return w_.size(); }
  void sum(torch::Tensor& t) override { w_.sum(t); }

 private:
  dist::World& w_;
};

TEST(SyncBatchNorm, TwoReplicasOfThreeImagesNormaliseAndDifferentiateAsOneBatchOfSix) {
  torch::manual_seed(3);
  const auto x = torch::randn({6, 4, 5, 3}, torch::kDouble) * 2 + 0.5;
  const auto r = torch::randn({6, 4, 5, 3}, torch::kDouble);  // loss = sum(y * r)
  auto make = [] {
    torch::nn::BatchNorm2d bn(4);
    bn->to(torch::kDouble);
    torch::NoGradGuard g;
    bn->weight.copy_(torch::tensor({1.0, 2.0, -0.5, 0.3}, torch::kDouble));
    bn->bias.copy_(torch::tensor({0.1, 0.0, 1.0, -2.0}, torch::kDouble));
    return bn;
  };
  // Stock BatchNorm2d on the whole batch, the reference.
  auto ref = make();
  auto xr = x.clone().requires_grad_(true);
  auto yr = ref->forward(xr);
  (yr * r).sum().backward();

  std::mutex m;
  torch::Tensor y[2], dx[2], dw[2], db[2], rm[2], rv[2];
  on_ranks(2, [&](dist::World& w) {
    auto bn = make();
    WorldReplicas replicas(w);
    const int64_t k = w.rank();
    auto xk = x.slice(0, 3 * k, 3 * k + 3).clone().requires_grad_(true);
    auto yk = model::sync_batch_norm(xk, *bn, replicas);
    (yk * r.slice(0, 3 * k, 3 * k + 3)).sum().backward();
    std::lock_guard<std::mutex> lock(m);
    y[k] = yk.detach();
    dx[k] = xk.grad();
    dw[k] = bn->weight.grad();
    db[k] = bn->bias.grad();
    rm[k] = bn->running_mean.clone();
    rv[k] = bn->running_var.clone();
  });
  EXPECT_TRUE(torch::allclose(torch::cat({y[0], y[1]}), yr, 1e-10, 1e-10));
  EXPECT_TRUE(torch::allclose(torch::cat({dx[0], dx[1]}), xr.grad(), 1e-10, 1e-10));
  // Each replica holds its share of the parameters' gradients: they sum to the whole's.
  EXPECT_TRUE(torch::allclose(dw[0] + dw[1], ref->weight.grad(), 1e-10, 1e-10));
  EXPECT_TRUE(torch::allclose(db[0] + db[1], ref->bias.grad(), 1e-10, 1e-10));
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE(torch::allclose(rm[k], ref->running_mean, 1e-12, 1e-12));
    EXPECT_TRUE(torch::allclose(rv[k], ref->running_var, 1e-12, 1e-12));
  }
  // One replica alone: BatchNorm2d's own results.
  on_ranks(1, [&](dist::World& w) {
    auto bn = make();
    WorldReplicas replicas(w);
    auto x1 = x.clone().requires_grad_(true);
    auto y1 = model::sync_batch_norm(x1, *bn, replicas);
    (y1 * r).sum().backward();
    EXPECT_TRUE(torch::allclose(y1, yr, 1e-10, 1e-10));
    EXPECT_TRUE(torch::allclose(x1.grad(), xr.grad(), 1e-10, 1e-10));
    EXPECT_TRUE(torch::allclose(bn->weight.grad(), ref->weight.grad(), 1e-10, 1e-10));
  });
}

}  // namespace
}  // namespace mvcnet::test
