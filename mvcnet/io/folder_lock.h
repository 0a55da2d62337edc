// An advisory lock on an output folder, held while one process writes it: a second
// writer (another mvcnet-train on the same run.output, say) is refused, naming the
// holder's pid, instead of both writing one folder. The lock is flock(2) on
// FOLDER/.lock, so the kernel drops it when the holder exits, however it exits (kill -9
// included): a stale lock file never blocks a later run.
#pragma once

#include <string>

namespace mvcnet::io {

class FolderLock {
 public:
  // Creates `folder` if needed and takes its lock; `what` names the folder's role in
  // the error ("run.output", "--out").
  FolderLock(const std::string& folder, const std::string& what);
  ~FolderLock();
  FolderLock(FolderLock&& other) noexcept;
  FolderLock& operator=(FolderLock&&) = delete;
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

// Throws as FolderLock would when another process holds `folder`'s lock; creates nothing.
void check_not_locked(const std::string& folder, const std::string& what);

}  // namespace mvcnet::io
