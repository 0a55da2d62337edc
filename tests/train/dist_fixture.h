// Helpers for the tests of several processes: ranks as threads of this process (one
// dist::World each, rendezvous on a store this process serves), and the tools run as
// child processes with the torchrun environment.
#pragma once

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mvcnet/dist/world.h"

namespace mvcnet::test {

// A rendezvous store served by this process on a port the system picks.
inline std::unique_ptr<c10d::TCPStore> serve_store() {
  c10d::TCPStoreOptions so;
  so.port = 0;
  so.isServer = true;
  so.waitWorkers = false;
  return std::make_unique<c10d::TCPStore>("127.0.0.1", so);
}

// Runs body(world) on `n` threads, each a rank of one world.
inline void on_ranks(int n, const std::function<void(dist::World&)>& body, double timeout_s = 30) {
  const auto server = serve_store();
  std::vector<std::thread> threads;
  std::vector<std::string> errors(static_cast<size_t>(n));
  for (int r = 0; r < n; ++r)
    threads.emplace_back([&, r] {
      try {
        dist::Environment env;
        env.rank = r;
        env.world_size = n;
        env.local_rank = r;
        env.local_world_size = n;
        env.master_port = server->getPort();
        env.agent_store = true;
        auto world = dist::World::join(env, {"gloo", timeout_s});
        body(*world);
      } catch (const std::exception& e) {
        errors[size_t(r)] = e.what();
      }
    });
  for (auto& t : threads) t.join();
  for (int r = 0; r < n; ++r) EXPECT_EQ(errors[size_t(r)], "") << "rank " << r;
}

// A tool of build/bin (or a program by absolute path) as a child process, its output in `log`.
struct Child {
  pid_t pid = -1;
  std::filesystem::path log;
  int code = -1;  // exit status (128 + signal), once waited for
};

inline Child spawn(const std::string& tool, const std::vector<std::string>& args,
                   const std::map<std::string, std::string>& env,
                   const std::filesystem::path& log) {
  Child c;
  c.log = log;
  std::filesystem::create_directories(log.parent_path());
  const std::string program = tool[0] == '/' ? tool : std::string(MVCNET_BIN_DIR) + "/" + tool;
  c.pid = ::fork();
  if (c.pid == 0) {
    FILE* f = std::fopen(log.c_str(), "w");
    if (f) {
      ::dup2(fileno(f), 1);
      ::dup2(fileno(f), 2);
    }
    for (const char* v : {"RANK", "WORLD_SIZE", "LOCAL_RANK", "LOCAL_WORLD_SIZE", "MASTER_ADDR",
                          "MASTER_PORT", "TORCHELASTIC_USE_AGENT_STORE"})
      ::unsetenv(v);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<std::string> all{program};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(program.c_str(), argv.data());
    std::perror("execv");
    ::_exit(127);
  }
  return c;
}

// Waits at most timeout_s; a child still running then is killed (code -1).
inline int wait_for(Child& c, double timeout_s) {
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(int64_t(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < end) {
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
      c.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return c.code;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(c.pid, SIGKILL);
  ::waitpid(c.pid, nullptr, 0);
  return c.code = -1;
}

inline std::string text_of(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A free TCP port for a rendezvous the test does not serve itself.
inline int free_port() { return serve_store()->getPort(); }

}  // namespace mvcnet::test
