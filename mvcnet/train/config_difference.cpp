#include "mvcnet/train/config_difference.h"

#include <yaml-cpp/yaml.h>

#include <functional>
#include <set>

namespace mvcnet::train {

std::string config_difference(const std::string& a, const std::string& b) {
  std::function<std::string(const YAML::Node&, const YAML::Node&, const std::string&)> diff =
      [&](const YAML::Node& x, const YAML::Node& y, const std::string& path) -> std::string {
    if (path == "train.iterations") return "";
    if (x.IsMap() && y.IsMap()) {
      std::set<std::string> keys;
      for (const auto& kv : x) keys.insert(kv.first.Scalar());
      for (const auto& kv : y) keys.insert(kv.first.Scalar());
      for (const auto& k : keys) {
        const std::string d = diff(x[k], y[k], path.empty() ? k : path + "." + k);
        if (!d.empty()) return d;
      }
      return "";
    }
    YAML::Emitter ex, ey;
    ex << x;
    ey << y;
    return std::string(ex.c_str()) == ey.c_str() ? "" : "key '" + path + "'";
  };
  const YAML::Node x = YAML::Load(a), y = YAML::Load(b);
  return diff(x, y, "");
}

}  // namespace mvcnet::train
