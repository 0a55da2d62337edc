// Written at build time by version_info.cmake (from the CMake project's VERSION and
// `git rev-parse`); a generated version_info.cpp defines them.
#pragma once

namespace mvcnet::io {
extern const char* const kProjectVersion;
extern const char* const kProjectCommit;
}  // namespace mvcnet::io
