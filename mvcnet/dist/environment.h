// The environment contract of torchrun (and of mvcnet's own --nproc launcher): every
// process of a run learns its place from RANK, WORLD_SIZE, LOCAL_RANK,
// LOCAL_WORLD_SIZE, MASTER_ADDR and MASTER_PORT. TORCHELASTIC_USE_AGENT_STORE=True means
// a launcher already serves the rendezvous store on MASTER_PORT, so rank 0 joins it as a
// client instead of serving it.
#pragma once

#include <cstdint>
#include <string>

namespace mvcnet::dist {

struct Environment {
  int64_t rank = 0, world_size = 1;
  int64_t local_rank = 0, local_world_size = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;  // torch.distributed's default (TCPStoreOptions::kDefaultPort)
  bool agent_store = false;
  bool distributed() const { return world_size > 1; }
};

// Reads the variables above. None set: one process. Errors name the variable and its
// value (a rank outside [0, WORLD_SIZE), a port outside 1..65535, RANK without
// WORLD_SIZE, ...).
Environment read_environment();

// CPU threads for one process: `requested` when > 0, else this machine's cores shared
// among the processes on it (at least 1).
int threads_per_process(int requested, const Environment& env);

}  // namespace mvcnet::dist
