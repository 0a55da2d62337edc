#include "mvcnet/io/atomic_file.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <system_error>

namespace mvcnet::io {

void write_atomically(const std::string& path,
                      const std::function<void(const std::string&)>& write) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (target.has_parent_path() && !fs::is_directory(target.parent_path()))
    throw std::runtime_error(path + ": the folder " + target.parent_path().string() +
                             " does not exist");
  const std::string temp = path + ".tmp." + std::to_string(::getpid());
  try {
    write(temp);
    std::error_code ec;
    fs::rename(temp, target, ec);
    if (ec) throw std::runtime_error(path + ": cannot rename the temporary file: " + ec.message());
  } catch (const std::exception& e) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    // Writers' own errors name the file; a library's (LibTorch's "file write failed",
    // say) gets it here.
    const std::string what = e.what();
    if (what.rfind(path + ":", 0) == 0) throw;
    throw std::runtime_error(path + ": cannot write (" + what.substr(0, what.find('\n')) + ")");
  } catch (...) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw;
  }
}

std::vector<std::string> remove_stale_temporaries(const std::string& folder) {
  namespace fs = std::filesystem;
  static const std::regex temporary(R"(.+\.tmp\.[0-9]+(\.png)?)");
  std::vector<std::string> removed;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_regular_file() || !std::regex_match(name, temporary)) continue;
    if (fs::remove(entry.path(), ec)) removed.push_back(name);
  }
  return removed;
}

void write_text_atomically(const std::string& path, const std::string& text) {
  write_bytes_atomically(path, text);
}

void write_bytes_atomically(const std::string& path, const std::string& bytes) {
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    f.close();
    if (!f) throw std::runtime_error(path + ": cannot write (disk full or not writable?)");
  });
}

}  // namespace mvcnet::io
