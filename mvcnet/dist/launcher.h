// The local launcher behind `--nproc N` (mvcnet-train, mvcnet-fuse): N ranks of the same
// command on this machine under the torchrun environment contract. Like torchrun's
// agent, the launcher serves the rendezvous store itself (on a free port, so no port is
// ever taken twice) and every rank joins it as a client.
#pragma once

#include <string>
#include <vector>

namespace mvcnet::dist {

struct LaunchOptions {
  int nproc = 1;
  std::vector<std::string> arguments;  // every rank's command line after the program name
  std::string log_dir;                 // every rank's output in log_dir/rank<r>.log
  bool append_logs = false;            // after an earlier run's (a resumed run); else replaced
  bool echo_rank0 = true;              // rank 0's output also on this process's stdout
  double grace_s = 10;  // once a rank fails or a signal comes: SIGTERM, then SIGKILL after this
};

// Runs the ranks (this program, /proc/self/exe) to the end and returns the run's exit
// status: 0 when every rank succeeded, else the first failing rank's (128 + signal for a
// rank killed by a signal), after stopping the others. SIGINT, SIGTERM and SIGHUP sent
// to the launcher are forwarded to every rank. Throws only when the ranks cannot start.
int launch_local(const LaunchOptions& options);

// argv[1..] without `option` and its value (as "--nproc N" or "--nproc=N"): the command
// line each rank runs.
std::vector<std::string> arguments_without(int argc, char** argv, const std::string& option);

// Exit status as a shell reports it (128 + signal for a signal), from waitpid's status.
int exit_code(int wait_status);

}  // namespace mvcnet::dist
