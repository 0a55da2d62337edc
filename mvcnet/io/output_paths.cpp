#include "mvcnet/io/output_paths.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "mvcnet/io/atomic_file.h"

namespace mvcnet::io {
namespace {

namespace fs = std::filesystem;

constexpr const char* kMarker = ".mvcnet-output";

bool within(const fs::path& inner, const fs::path& outer) {
  const auto m = std::mismatch(outer.begin(), outer.end(), inner.begin(), inner.end());
  return !outer.empty() && m.first == outer.end();
}

}  // namespace

void check_not_input(const std::string& output, const std::string& output_option,
                     const InputPath& input) {
  std::error_code ec;
  const fs::path out = fs::weakly_canonical(fs::absolute(output), ec);
  const fs::path in = fs::weakly_canonical(fs::absolute(input.path), ec);
  std::string relation;
  if (out == in || (fs::exists(out, ec) && fs::exists(in, ec) && fs::equivalent(out, in, ec)))
    relation = " is ";
  else if (within(in, out))
    relation = " holds ";
  else if (within(out, in) && !input.output_may_be_inside)
    relation = " is inside ";
  if (relation.empty()) return;
  throw std::runtime_error(output_option + " " + output + relation + input.option + " " +
                           input.path + ": a tool never writes over its input; choose another " +
                           output_option);
}

namespace {

// The entries claim_output_folder would remove; throws when it would refuse the folder.
std::vector<fs::path> replaced_entries(const std::string& out, const std::string& option,
                                       const std::string& tool,
                                       const std::vector<InputPath>& inputs,
                                       const std::vector<std::string>& keep) {
  for (const auto& input : inputs) check_not_input(out, option, input);
  if (fs::exists(out) && !fs::is_directory(out))
    throw std::runtime_error(option + " " + out + ": exists and is not a folder");
  std::vector<fs::path> old;
  if (!fs::exists(out)) return old;
  std::string owner;
  if (std::ifstream m(fs::path(out) / kMarker); m) std::getline(m, owner);
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    if (name == ".lock" || name == kMarker ||
        std::find(keep.begin(), keep.end(), name) != keep.end())
      continue;
    old.push_back(e.path());
  }
  if (!old.empty() && owner != tool)
    throw std::runtime_error(option + " " + out + ": is not empty (" + old.front().string() +
                             ") and was not written by " + tool +
                             "; choose an empty or new folder");
  // Replacing this tool's earlier output must not take another run with it: a folder
  // inside it, at any depth, that a tool wrote (mvcnet-eval's default PRED/eval, also
  // under mvcnet-live's OUT/fused; a map; a training run).
  auto check_folder = [&](const fs::path& p) {
    std::error_code ec;
    std::string inner;
    if (std::ifstream m(p / kMarker); m) std::getline(m, inner);
    if (inner.empty() && (fs::exists(p / ".lock", ec) || fs::exists(p / "checkpoints", ec)))
      inner = "a training run";
    if (!inner.empty())
      throw std::runtime_error(option + " " + out + ": holds " + p.string() + ", the output of " +
                               inner + ", which replacing " + tool +
                               "'s earlier output would remove: move it out of " + out +
                               ", or choose another " + option);
  };
  for (const auto& p : old) {
    std::error_code ec;
    if (!fs::is_directory(p, ec) || fs::is_symlink(p, ec)) continue;
    check_folder(p);
    for (auto it = fs::recursive_directory_iterator(p, ec); !ec && it != fs::end(it);
         it.increment(ec))
      if (it->is_directory(ec) && !it->is_symlink(ec)) check_folder(it->path());
  }
  return old;
}

}  // namespace

void check_output_folder(const std::string& out, const std::string& option, const std::string& tool,
                         const std::vector<InputPath>& inputs,
                         const std::vector<std::string>& keep) {
  replaced_entries(out, option, tool, inputs, keep);
  check_not_locked(out, option);
}

FolderLock claim_output_folder(const std::string& out, const std::string& option,
                               const std::string& tool, const std::vector<InputPath>& inputs,
                               const std::vector<std::string>& keep) {
  replaced_entries(out, option, tool, inputs, keep);  // refused before anything is created
  FolderLock lock(out, option);
  const fs::path marker = fs::path(out) / kMarker;
  const auto old = replaced_entries(out, option, tool, inputs, keep);
  if (!old.empty())
    spdlog::info("{} {}: replacing the earlier outputs of {} there ({} entries)", option, out, tool,
                 old.size());
  for (const auto& p : old) fs::remove_all(p);
  write_text_atomically(marker.string(), tool + "\n");
  return lock;
}

bool check_output_file(const std::string& out, const std::string& option,
                       const std::vector<InputPath>& inputs,
                       const std::function<bool(const std::string&)>& is_own) {
  for (const auto& input : inputs) check_not_input(out, option, input);
  std::error_code ec;
  // A link would be replaced by a file (and what it points to left as it was).
  if (fs::is_symlink(out, ec))
    throw std::runtime_error(option + " " + out + ": is a symbolic link (to " +
                             fs::read_symlink(out, ec).string() +
                             "); give the file itself, or a new name");
  const fs::path file = fs::weakly_canonical(fs::absolute(out), ec);
  if (fs::is_directory(file, ec))
    throw std::runtime_error(option + " " + out + ": is a folder; give a file name (e.g. " +
                             (fs::path(out) / "model.pt").string() + ")");
  for (fs::path dir = file.parent_path(); !dir.empty(); dir = dir.parent_path()) {
    for (const char* mark : {kMarker, ".lock"})
      if (fs::exists(dir / mark, ec)) {
        std::string owner;
        if (std::ifstream m(dir / kMarker); m) std::getline(m, owner);
        throw std::runtime_error(option + " " + out + ": lies inside " + dir.string() +
                                 ", the output folder of " +
                                 (owner.empty() ? std::string("a tool") : owner) + " (its " + mark +
                                 "); a tool never writes into another run's folder: choose a file "
                                 "outside it");
      }
    if (dir == dir.root_path()) break;
  }
  if (!fs::exists(file, ec)) return false;
  if (!fs::is_regular_file(file, ec) || !is_own(file.string()))
    throw std::runtime_error(option + " " + out +
                             ": exists and was not written by this tool; it is left as it is: "
                             "remove it or choose another " +
                             option);
  return true;
}

}  // namespace mvcnet::io
