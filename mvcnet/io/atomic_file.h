#pragma once

#include <functional>
#include <string>
#include <vector>

namespace mvcnet::io {

// Calls write(temp_path) to produce the file next to `path`, then renames it over
// `path`, so readers never see a half-written output. On any exception the temporary
// file is removed and the exception propagates; `path` is untouched.
void write_atomically(const std::string& path,
                      const std::function<void(const std::string&)>& write);

// The temporary files write_atomically leaves when its process is killed (PATH.tmp.PID,
// PATH.tmp.PID.png) directly in `folder`, removed; returns their names. Call it only
// while holding the folder's lock (FolderLock): another writer's are live.
std::vector<std::string> remove_stale_temporaries(const std::string& folder);

// A text file, atomically; errors name the file.
void write_text_atomically(const std::string& path, const std::string& text);
// Any bytes, atomically (LibTorch archives are serialised to memory first: its file
// writer calls std::terminate when a write fails, from a destructor, on a full disk).
void write_bytes_atomically(const std::string& path, const std::string& bytes);

}  // namespace mvcnet::io
