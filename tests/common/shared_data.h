// ../shared/data beside the checkout (the small real RGB-D samples), or an empty path
// when it is not there: a user's clone has none, and those tests skip saying so.
#pragma once

#include <filesystem>

namespace mvcnet::test {

inline std::filesystem::path shared_data() {
  const auto p = std::filesystem::path(MVCNET_SOURCE_DIR) / ".." / "shared" / "data";
  return std::filesystem::is_directory(p) ? std::filesystem::canonical(p) : std::filesystem::path();
}

}  // namespace mvcnet::test
