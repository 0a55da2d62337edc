// The processes of one run as a group: c10d's rendezvous store (TCPStore) and process
// group (Gloo for CPU tensors; NCCL for CUDA tensors where the LibTorch build has it).
// A world of one process needs neither: every collective is then a no-op, so callers
// write one code path. Every collective is called by every rank in the same order.
#pragma once

#include <torch/types.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mvcnet/dist/environment.h"

namespace mvcnet::dist {

struct WorldOptions {
  std::string backend = "auto";  // auto | gloo | nccl (auto: nccl for CUDA when built, else gloo)
  double timeout_s = 300;        // rendezvous, store waits and collectives
  torch::Device device = torch::kCPU;  // where the tensors passed to collectives live
};

// "auto", "gloo" or "nccl" resolved for `device`; throws std::invalid_argument for an
// unknown name or a backend this build lacks.
std::string resolve_backend(const std::string& backend, const torch::Device& device);
// The backends this LibTorch build has ("gloo", and "nccl" where built).
std::vector<std::string> available_backends();

// A collective in flight; wait() rethrows its error.
class Pending {
 public:
  explicit Pending(std::function<void()> wait = {}) : wait_(std::move(wait)) {}
  void wait();

 private:
  std::function<void()> wait_;
};

class World {
 public:
  // Joins the run that `env` describes (blocking until every rank has come, at most the
  // timeout). Errors name MASTER_ADDR/MASTER_PORT, WORLD_SIZE or the backend.
  static std::shared_ptr<World> join(const Environment& env, const WorldOptions& options = {});
  // A world of one process (no store, no process group).
  static std::shared_ptr<World> solo();
  ~World();

  int64_t rank() const { return rank_; }
  int64_t size() const { return size_; }
  bool leader() const { return rank_ == 0; }
  const std::string& backend() const { return backend_; }
  std::chrono::milliseconds timeout() const { return timeout_; }

  // In-place sum over the ranks of one dense tensor (same shape and dtype on every rank),
  // on any device: a tensor the backend cannot reduce where it is (a CUDA tensor on Gloo,
  // a CPU tensor on NCCL) goes through a copy on the backend's device.
  void sum(torch::Tensor& t);
  Pending sum_async(torch::Tensor& t);
  // Rank `root`'s tensors copied into every rank's (in place; same shapes everywhere).
  void broadcast(std::vector<torch::Tensor>& tensors, int64_t root = 0);
  // Every rank's string, in rank order (through the store).
  std::vector<std::string> all_gather(const std::string& mine);
  // Every rank reports the error of a phase ("" = none). If any rank failed, throws on
  // every rank: a failed rank its own message, the others one naming the failed ranks.
  void agree(const std::string& phase, const std::string& error);
  // The end of a run: rank 0, whose store the others may still be reading (when it
  // serves it), waits until every rank has arrived here.
  void finish();
  // The store, for jobs that only exchange small messages (sharded fusion).
  void set(const std::string& key, const std::string& value);
  std::string get(const std::string& key);  // waits for the key at most the timeout

  struct Impl;

 private:
  World() = default;
  int64_t rank_ = 0, size_ = 1;
  std::string backend_ = "none";
  std::chrono::milliseconds timeout_{0};
  torch::Device device_ = torch::kCPU;  // where the backend reduces (NCCL: the rank's GPU)
  int64_t gathers_ = 0;                 // store collectives so far: their keys are unique
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcnet::dist
