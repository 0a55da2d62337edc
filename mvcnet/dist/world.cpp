#include "mvcnet/dist/world.h"

#include <unistd.h>

#include <c10/util/Exception.h>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#ifdef USE_C10D_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

#include <cstdlib>
#include <map>
#include <stdexcept>

namespace mvcnet::dist {
namespace {

std::string what(const std::exception& e) {
  if (auto* c = dynamic_cast<const c10::Error*>(&e)) return c->what_without_backtrace();
  return e.what();
}

std::string seconds(std::chrono::milliseconds t) { return std::to_string(t.count() / 1000) + " s"; }

std::vector<uint8_t> bytes(const std::string& s) { return {s.begin(), s.end()}; }

}  // namespace

struct World::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroup> group;
  std::map<std::string, std::string> solo_store;
};

std::vector<std::string> available_backends() {
  std::vector<std::string> b{"gloo"};
#ifdef USE_C10D_NCCL
  b.push_back("nccl");
#endif
  return b;
}

std::string resolve_backend(const std::string& backend, const torch::Device& device) {
  const auto have = available_backends();
  const bool nccl = std::find(have.begin(), have.end(), "nccl") != have.end();
  if (backend == "auto") return device.is_cuda() && nccl ? "nccl" : "gloo";
  if (backend == "gloo") return backend;
  if (backend == "nccl") {
    if (!nccl)
      throw std::invalid_argument(
          "nccl: this LibTorch build has no NCCL (Debian's is CPU-only); use gloo or auto");
    if (!device.is_cuda())
      throw std::invalid_argument("nccl reduces CUDA tensors only; the run's device is " +
                                  device.str() + " (use gloo or auto)");
    return backend;
  }
  throw std::invalid_argument("'" + backend + "': expected auto, gloo or nccl");
}

void Pending::wait() {
  if (wait_) wait_();
}

World::~World() = default;

std::shared_ptr<World> World::solo() {
  std::shared_ptr<World> w(new World);
  w->impl_ = std::make_unique<Impl>();
  return w;
}

std::shared_ptr<World> World::join(const Environment& env, const WorldOptions& o) {
  auto w = solo();
  w->rank_ = env.rank;
  w->size_ = env.world_size;
  w->timeout_ = std::chrono::milliseconds(int64_t(o.timeout_s * 1000));
  if (!(o.timeout_s > 0))
    throw std::invalid_argument("distributed timeout must be > 0 s, got " +
                                std::to_string(o.timeout_s));
  if (!env.distributed()) return w;
  w->backend_ = resolve_backend(o.backend, o.device);
  w->device_ = w->backend_ == "nccl" ? o.device : torch::Device(torch::kCPU);
  const std::string where =
      "MASTER_ADDR=" + env.master_addr + " MASTER_PORT=" + std::to_string(env.master_port);
  const std::string me = "rank " + std::to_string(env.rank);

  c10d::TCPStoreOptions so;
  so.port = uint16_t(env.master_port);
  so.isServer = env.rank == 0 && !env.agent_store;
  so.waitWorkers = false;
  so.timeout = w->timeout_;
  if (so.isServer) so.numWorkers = size_t(env.world_size);
  c10::intrusive_ptr<c10d::Store> tcp;
  try {
    tcp = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
  } catch (const std::exception& e) {
    throw std::runtime_error(me + ": cannot " + std::string(so.isServer ? "serve" : "reach") +
                             " the rendezvous store at " + where + " within " +
                             seconds(w->timeout_) + ": " + what(e) +
                             (so.isServer ? " (a second process with RANK=0, or another program on "
                                            "MASTER_PORT? every process needs its own RANK)"
                                          : ""));
  }
  // torchrun's agent store outlives a restart of the workers: every attempt gets its own
  // keys, as torch.distributed does.
  const char* attempt = std::getenv("TORCHELASTIC_RESTART_COUNT");
  const std::string prefix = std::string("mvcnet/attempt_") + (attempt ? attempt : "0");
  tcp = c10::make_intrusive<c10d::PrefixStore>(prefix, tcp);
  w->impl_->store = tcp;

  // One process per rank: a RANK given twice would let the spare wait out its timeout
  // (or, worse, take another's place in the group).
  const std::string rank_key = "rank_taken/" + std::to_string(env.rank);
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  const std::string whoami = std::string(host) + " pid " + std::to_string(::getpid());
  try {
    if (tcp->add(rank_key, 1) > 1) {
      const auto owner = tcp->get(rank_key + "/by");
      throw std::runtime_error(
          me + " (" + whoami + "): RANK=" + std::to_string(env.rank) +
          " is taken by another process of this run (" + std::string(owner.begin(), owner.end()) +
          "): every process needs its own RANK in 0.." + std::to_string(env.world_size - 1));
    }
    tcp->set(rank_key + "/by", std::vector<uint8_t>(whoami.begin(), whoami.end()));
  } catch (const c10::Error& e) {
    throw std::runtime_error(me + ": the rendezvous store at " + where + " failed: " + what(e));
  }
  // Every rank must agree on the world's size before anyone waits for ranks that will
  // never come; rank order, so the lowest disagreeing pair is reported at once.
  const std::string size = std::to_string(env.world_size);
  w->set("world_size/" + std::to_string(env.rank), size);
  for (int64_t r = 0; r < env.world_size; ++r) {
    if (r == env.rank) continue;
    const std::string theirs = w->get("world_size/" + std::to_string(r));
    if (theirs != size)
      throw std::runtime_error(me + ": WORLD_SIZE=" + size + " but rank " + std::to_string(r) +
                               " has WORLD_SIZE=" + theirs);
  }

  try {
    if (w->backend_ == "gloo") {
      auto opts = c10d::ProcessGroupGloo::Options::create(w->timeout_);
      if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"))
        opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
      else
        opts->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
      opts->threads = 2;  // torch.distributed's default: 2 per device
      w->impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(
          c10::make_intrusive<c10d::PrefixStore>("gloo", tcp), int(env.rank), int(env.world_size),
          opts);
    } else {
#ifdef USE_C10D_NCCL
      auto opts = c10d::ProcessGroupNCCL::Options::create();
      opts->timeout = w->timeout_;
      w->impl_->group = c10::make_intrusive<c10d::ProcessGroupNCCL>(
          c10::make_intrusive<c10d::PrefixStore>("nccl", tcp), int(env.rank), int(env.world_size),
          opts);
#endif
    }
  } catch (const std::exception& e) {
    throw std::runtime_error(me + ": the " + w->backend_ + " process group did not form (" + where +
                             ", WORLD_SIZE=" + std::to_string(env.world_size) + "): " + what(e));
  }
  return w;
}

Pending World::sum_async(torch::Tensor& t) {
  if (size_ == 1) return Pending();
  if (t.device() != device_) {
    auto there = t.to(device_);
    auto pending = sum_async(there);
    return Pending([pending, there, target = t]() mutable {
      pending.wait();
      target.copy_(there);
    });
  }
  std::vector<at::Tensor> v{t};
  c10::intrusive_ptr<c10d::Work> work;
  try {
    work = impl_->group->allreduce(v);
  } catch (const std::exception& e) {
    throw std::runtime_error("rank " + std::to_string(rank_) + ": all-reduce failed: " + what(e));
  }
  return Pending([work, rank = rank_] {
    try {
      work->wait();
    } catch (const std::exception& e) {
      throw std::runtime_error("rank " + std::to_string(rank) +
                               ": all-reduce failed (has another rank stopped?): " + what(e));
    }
  });
}

void World::sum(torch::Tensor& t) { sum_async(t).wait(); }

void World::broadcast(std::vector<torch::Tensor>& tensors, int64_t root) {
  if (size_ == 1 || tensors.empty()) return;
  // One message per dtype: the tensors flattened into one buffer.
  std::map<c10::ScalarType, std::vector<torch::Tensor*>> by_type;
  for (auto& t : tensors) by_type[t.scalar_type()].push_back(&t);
  for (auto& [type, group] : by_type) {
    std::vector<torch::Tensor> flat_parts;
    for (auto* t : group) flat_parts.push_back(t->reshape({-1}));
    std::vector<at::Tensor> v{torch::cat(flat_parts).to(device_)};
    c10d::BroadcastOptions bo;
    bo.rootRank = root;
    try {
      impl_->group->broadcast(v, bo)->wait();
    } catch (const std::exception& e) {
      throw std::runtime_error("rank " + std::to_string(rank_) +
                               ": broadcast failed (has another rank stopped?): " + what(e));
    }
    int64_t offset = 0;
    torch::NoGradGuard no_grad;
    for (auto* t : group) {
      t->copy_(v[0].slice(0, offset, offset + t->numel()).view(t->sizes()));
      offset += t->numel();
    }
  }
}

void World::set(const std::string& key, const std::string& value) {
  if (!impl_->store) {
    impl_->solo_store[key] = value;
    return;
  }
  impl_->store->set(key, bytes(value));
}

std::string World::get(const std::string& key) {
  if (!impl_->store) {
    auto it = impl_->solo_store.find(key);
    if (it == impl_->solo_store.end()) throw std::runtime_error("no key '" + key + "'");
    return it->second;
  }
  try {
    impl_->store->wait({key}, timeout_);
    const auto v = impl_->store->get(key);
    return {v.begin(), v.end()};
  } catch (const std::exception& e) {
    throw std::runtime_error("rank " + std::to_string(rank_) + ": no word within " +
                             seconds(timeout_) + " for '" + key +
                             "' (has another rank stopped?): " + what(e));
  }
}

std::vector<std::string> World::all_gather(const std::string& mine) {
  if (size_ == 1) return {mine};
  const std::string prefix = "gather/" + std::to_string(gathers_++) + "/";
  set(prefix + std::to_string(rank_), mine);
  std::vector<std::string> all;
  for (int64_t r = 0; r < size_; ++r)
    all.push_back(r == rank_ ? mine : get(prefix + std::to_string(r)));
  return all;
}

void World::finish() {
  if (size_ == 1) return;
  set("finished/" + std::to_string(rank_), "");
  if (leader())
    for (int64_t r = 1; r < size_; ++r) get("finished/" + std::to_string(r));
}

void World::agree(const std::string& phase, const std::string& error) {
  const auto errors = all_gather(error);
  if (!error.empty()) throw std::runtime_error(error);
  std::string failed, first;
  for (size_t r = 0; r < errors.size(); ++r)
    if (!errors[r].empty()) {
      failed += (failed.empty() ? "" : ", ") + std::to_string(r);
      if (first.empty()) first = errors[r];
    }
  if (!failed.empty())
    throw std::runtime_error("rank " + failed + " failed while " + phase + ": " + first);
}

}  // namespace mvcnet::dist
