// A config file that documents a reader's defaults (configs/base.yaml, configs/track.yaml)
// must list every key the reader asks for, with the reader's fallback as its value, and
// nothing else: one source of truth, the struct defaults the readers fall back to.
#pragma once

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <functional>
#include <map>
#include <string>

#include "mvcnet/config/config.h"

namespace mvcnet::test {

// Scalars compare as numbers where both are numbers, else as text; lists element-wise.
inline bool same_yaml_value(const YAML::Node& a, const YAML::Node& b) {
  if (a.IsSequence() || b.IsSequence()) {
    if (!(a.IsSequence() && b.IsSequence()) || a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
      if (!same_yaml_value(a[i], b[i])) return false;
    return true;
  }
  if (!a.IsScalar() || !b.IsScalar()) return a.IsScalar() == b.IsScalar();
  const std::string x = a.Scalar(), y = b.Scalar();
  char *ex = nullptr, *ey = nullptr;
  const double dx = std::strtod(x.c_str(), &ex), dy = std::strtod(y.c_str(), &ey);
  if (!x.empty() && !y.empty() && *ex == 0 && *ey == 0) return dx == dy;
  return x == y;
}

// `documented`: the file's keys as written; `read`: a Config a reader has been run on.
inline void expect_documents_defaults(const YAML::Node& documented, const config::Config& read,
                                      const std::string& file) {
  std::map<std::string, YAML::Node> written;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n,
                                                                        const std::string& path) {
    for (const auto& kv : n) {
      const std::string key = (path.empty() ? "" : path + ".") + kv.first.Scalar();
      if (key == "base") continue;
      if (kv.second.IsMap())
        walk(kv.second, key);
      else
        written[key] = kv.second;
    }
  };
  walk(documented, "");
  const auto& defaults = read.fallbacks();
  EXPECT_FALSE(defaults.empty());
  for (const auto& [key, value] : defaults) {
    const auto w = written.find(key);
    if (w == written.end()) {
      ADD_FAILURE() << file << " does not document key '" << key << "' (default "
                    << YAML::Dump(value) << ")";
      continue;
    }
    EXPECT_TRUE(same_yaml_value(w->second, value))
        << file << ": key '" << key << "' is " << YAML::Dump(w->second)
        << ", the code's default is " << YAML::Dump(value);
  }
  for (const auto& [key, value] : written)
    EXPECT_TRUE(defaults.count(key)) << file << ": key '" << key << "' is read by no reader";
}

}  // namespace mvcnet::test
