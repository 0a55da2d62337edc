#include "mvcnet/dist/launcher.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>

#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>

extern char** environ;

namespace mvcnet::dist {
namespace {

using Clock = std::chrono::steady_clock;
std::atomic<int> g_signal{0};

extern "C" void remember_signal(int s) { g_signal = s; }

struct Rank {
  pid_t pid = -1;
  int out = -1;  // read end of the rank's stdout + stderr
  int log = -1;  // rank<r>.log
  bool running = true;
  int status = 0;
};

bool write_all(int fd, const char* p, size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= size_t(w);
  }
  return true;
}

const char* signal_name(int s) {
  const char* n = strsignal(s);
  return n ? n : "?";
}

}  // namespace

std::vector<std::string> arguments_without(int argc, char** argv, const std::string& option) {
  std::vector<std::string> out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == option) {
      ++i;
      continue;
    }
    if (a.rfind(option + "=", 0) == 0) continue;
    out.push_back(a);
  }
  return out;
}

int exit_code(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

int launch_local(const LaunchOptions& o) {
  if (o.nproc < 1)
    throw std::invalid_argument("--nproc must be >= 1, got " + std::to_string(o.nproc));
  std::filesystem::create_directories(o.log_dir);

  c10d::TCPStoreOptions so;
  so.port = 0;  // a free port, chosen by the system
  so.isServer = true;
  so.waitWorkers = false;
  c10d::TCPStore store("127.0.0.1", so);
  const int port = store.getPort();
  spdlog::info("launching {} ranks (rendezvous store on 127.0.0.1:{}); logs in {}/rank*.log",
               o.nproc, port, o.log_dir);

  struct sigaction sa {};
  sa.sa_handler = remember_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int = {}, old_term = {}, old_hup = {}, old_pipe = {};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  sigaction(SIGHUP, &sa, &old_hup);
  // A closed terminal pipe (`... | head`) must not kill the launcher: rank 0's echo stops.
  struct sigaction ignore = {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  sigaction(SIGPIPE, &ignore, &old_pipe);
  bool echo = o.echo_rank0;

  // A rank's command line and environment, made before fork: after fork in a process
  // with threads (the store's server) the child only calls async-signal-safe functions.
  std::vector<std::string> args{"mvcnet-rank"};
  args.insert(args.end(), o.arguments.begin(), o.arguments.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  auto environment_of = [&](int r) {
    const std::vector<std::pair<std::string, std::string>> contract{
        {"RANK", std::to_string(r)},
        {"LOCAL_RANK", std::to_string(r)},
        {"WORLD_SIZE", std::to_string(o.nproc)},
        {"LOCAL_WORLD_SIZE", std::to_string(o.nproc)},
        {"GROUP_RANK", "0"},
        {"MASTER_ADDR", "127.0.0.1"},
        {"MASTER_PORT", std::to_string(port)},
        {"TORCHELASTIC_USE_AGENT_STORE", "True"}};
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
      const std::string v = *e;
      const bool overridden = std::any_of(contract.begin(), contract.end(), [&](const auto& c) {
        return v.rfind(c.first + "=", 0) == 0;
      });
      if (!overridden) env.push_back(v);
    }
    for (const auto& [k, v] : contract) env.push_back(k + "=" + v);
    return env;
  };

  std::vector<Rank> ranks(size_t(o.nproc));
  auto restore_signals = [&] {
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
    sigaction(SIGHUP, &old_hup, nullptr);
    sigaction(SIGPIPE, &old_pipe, nullptr);
  };
  try {
    for (int r = 0; r < o.nproc; ++r) {
      auto& k = ranks[size_t(r)];
      const std::string log = o.log_dir + "/rank" + std::to_string(r) + ".log";
      k.log = ::open(log.c_str(),
                     O_WRONLY | O_CREAT | O_CLOEXEC | (o.append_logs ? O_APPEND : O_TRUNC), 0644);
      if (k.log < 0) throw std::runtime_error(log + ": cannot open (" + std::strerror(errno) + ")");
      int fds[2];
      if (::pipe2(fds, O_CLOEXEC) != 0)
        throw std::runtime_error("pipe: " + std::string(std::strerror(errno)));
      auto env = environment_of(r);
      std::vector<char*> envp;
      for (auto& e : env) envp.push_back(e.data());
      envp.push_back(nullptr);
      const pid_t parent = ::getpid();
      k.pid = ::fork();
      if (k.pid < 0) {
        ::close(fds[0]);
        ::close(fds[1]);
        throw std::runtime_error("fork: " + std::string(std::strerror(errno)));
      }
      if (k.pid == 0) {
        // The rank: its own process group (a terminal's Ctrl-C reaches it once, through
        // the launcher), stopped when the launcher dies.
        ::setpgid(0, 0);
        ::prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (::getppid() != parent) ::_exit(128 + SIGTERM);
        ::dup2(fds[1], 1);
        ::dup2(fds[1], 2);
        ::signal(SIGPIPE, SIG_DFL);
        ::execve("/proc/self/exe", argv.data(), envp.data());
        static const char msg[] = "rank: cannot start /proc/self/exe\n";
        write_all(2, msg, sizeof msg - 1);
        ::_exit(127);
      }
      ::close(fds[1]);
      k.out = fds[0];
    }
  } catch (...) {
    for (auto& k : ranks) {
      if (k.pid > 0) ::kill(k.pid, SIGKILL), ::waitpid(k.pid, nullptr, 0);
      if (k.out >= 0) ::close(k.out);
      if (k.log >= 0) ::close(k.log);
    }
    restore_signals();
    throw;
  }

  std::optional<int> failure;  // the first failing rank's exit code
  std::optional<Clock::time_point> kill_at;
  auto stop_others = [&](int sig) {
    for (auto& k : ranks)
      if (k.running) ::kill(k.pid, sig);
    if (!kill_at) kill_at = Clock::now() + std::chrono::milliseconds(int64_t(o.grace_s * 1000));
  };
  char buffer[1 << 16];
  for (;;) {
    std::vector<pollfd> fds;
    std::vector<size_t> who;
    for (size_t r = 0; r < ranks.size(); ++r)
      if (ranks[r].out >= 0) fds.push_back({ranks[r].out, POLLIN, 0}), who.push_back(r);
    const bool any_running =
        std::any_of(ranks.begin(), ranks.end(), [](const Rank& k) { return k.running; });
    if (fds.empty() && !any_running) break;
    if (!fds.empty())
      ::poll(fds.data(), fds.size(), 200);
    else
      ::usleep(200 * 1000);
    for (size_t i = 0; i < fds.size(); ++i) {
      if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      auto& k = ranks[who[i]];
      const ssize_t n = ::read(k.out, buffer, sizeof buffer);
      if (n > 0) {
        write_all(k.log, buffer, size_t(n));
        if (who[i] == 0 && echo && !write_all(1, buffer, size_t(n))) echo = false;
      } else if (n == 0 || errno != EINTR) {
        ::close(k.out);
        k.out = -1;
      }
    }
    if (const int s = g_signal.exchange(0)) {
      spdlog::warn("launcher: {} received; forwarding it to every rank", signal_name(s));
      if (!failure) failure = 128 + s;
      stop_others(s);
    }
    for (size_t r = 0; r < ranks.size(); ++r) {
      auto& k = ranks[r];
      if (!k.running) continue;
      int status = 0;
      if (::waitpid(k.pid, &status, WNOHANG) != k.pid) continue;
      k.running = false;
      k.status = status;
      const int code = exit_code(status);
      if (code == 0) continue;
      const std::string how = WIFSIGNALED(status) ? std::string("was killed by signal ") +
                                                        std::to_string(WTERMSIG(status)) + " (" +
                                                        signal_name(WTERMSIG(status)) + ")"
                                                  : "exited with status " + std::to_string(code);
      if (!failure) {
        failure = code;
        spdlog::error("launcher: rank {} {}; stopping the other ranks (its log: {}/rank{}.log)", r,
                      how, o.log_dir, r);
        stop_others(SIGTERM);
      }
    }
    if (kill_at && Clock::now() > *kill_at) {
      for (auto& k : ranks)
        if (k.running) ::kill(k.pid, SIGKILL);
      kill_at = Clock::now() + std::chrono::hours(1);
    }
  }
  for (auto& k : ranks) ::close(k.log);
  restore_signals();
  return failure.value_or(0);
}

}  // namespace mvcnet::dist
