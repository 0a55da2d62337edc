// Where a tool may write: never over, or around, one of its inputs; and an output
// folder that holds one run's outputs, never an earlier run's mixed in.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "mvcnet/io/folder_lock.h"

namespace mvcnet::io {

struct InputPath {
  std::string path, option;           // e.g. {"data/scene_000", "--tum"}
  bool output_may_be_inside = false;  // mvcnet-eval's default report folder PRED/eval
};

// Throws naming both options when `output` (a file or folder a tool is about to write)
// is the same file as an input, holds it (replacing the output would remove the input),
// or lies inside an input folder (unless the input allows it). Paths are compared after
// resolving links and relative parts; either may not exist yet.
void check_not_input(const std::string& output, const std::string& output_option,
                     const InputPath& input);

// Makes folder `out` ready for a complete new set of `tool`'s outputs and locks it for
// this process (FolderLock): an absent or empty folder is used; a folder this tool
// wrote before (its marker file .mvcnet-output names the tool) has its old contents
// removed, so old and new outputs are never mixed; any other non-empty folder is
// refused, naming it. Entries named in `keep` (the launcher's logs/) stay.
// What claim_output_folder checks, without writing anything: the --nproc launcher runs
// it before it creates OUT/logs, so that a folder the ranks would refuse is refused first.
// Also refuses a folder another process holds locked.
void check_output_folder(const std::string& out, const std::string& option, const std::string& tool,
                         const std::vector<InputPath>& inputs,
                         const std::vector<std::string>& keep = {});

FolderLock claim_output_folder(const std::string& out, const std::string& option,
                               const std::string& tool, const std::vector<InputPath>& inputs,
                               const std::vector<std::string>& keep = {});

// Checks that a tool may write the single file `out` (mvcnet-export's model): it is none
// of the inputs; no folder it lies in is a tool's output folder (one with the marker, or
// a tool's lock file: another run's files are never replaced); and, when it
// exists, `is_own(out)` recognises it as this tool's earlier output. That one is
// replaced (the return value says so, for a log line); anything else is refused, naming
// `option` and the path.
bool check_output_file(const std::string& out, const std::string& option,
                       const std::vector<InputPath>& inputs,
                       const std::function<bool(const std::string&)>& is_own);

}  // namespace mvcnet::io
