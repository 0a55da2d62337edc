#include "mvcnet/train/config_difference.h"

#include <yaml-cpp/yaml.h>

#include <functional>
#include <map>
#include <set>

#include "mvcnet/config/yaml_file.h"

namespace mvcnet::train {
namespace {

// Keys added after runs had been written, with the value those runs trained with: a
// checkpoint's config without the key is compared as if it had that value.
const std::map<std::string, std::string>& keys_added_since() {
  static const std::map<std::string, std::string> added{
      {"train.memory_format", "contiguous"},  // issue 15; NCHW before
      {"model.init", ""},                     // issue 16; trained from scratch (or vgg16) before
      // issue 28: batch statistics, no keyframe term, a fixed schedule before
      {"model.batch_norm", "batch"},
      {"model.keyframe_loss", "false"},
      {"train.early_stop_patience", "0"},
      {"train.early_stop_min_delta", "0.0"},
  };
  return added;
}

std::string text_of(const YAML::Node& node) {
  if (!node.IsDefined()) return "(absent)";
  YAML::Emitter e;
  e << YAML::Flow << node;
  return e.c_str();
}

}  // namespace

std::string config_difference(const std::string& a, const std::string& b) {
  std::function<std::string(const YAML::Node&, const YAML::Node&, const std::string&)> diff =
      [&](const YAML::Node& x, const YAML::Node& y, const std::string& path) -> std::string {
    if (path == "train.iterations") return "";
    if (x.IsMap() && y.IsMap()) {
      std::set<std::string> keys;
      for (const auto& kv : x) keys.insert(kv.first.Scalar());
      for (const auto& kv : y) keys.insert(kv.first.Scalar());
      for (const auto& k : keys) {
        const std::string key = path.empty() ? k : path + "." + k;
        const auto added = keys_added_since().find(key);
        const YAML::Node xk = !x[k] && added != keys_added_since().end() ? YAML::Node(added->second)
                                                                         : YAML::Node(x[k]);
        const std::string d = diff(xk, y[k], key);
        if (!d.empty()) return d;
      }
      return "";
    }
    const std::string tx = text_of(x), ty = text_of(y);
    return tx == ty ? "" : "key '" + path + "': " + tx + " in the run, " + ty + " now";
  };
  const YAML::Node x = config::load_yaml_text(a, "the run's config"),
                   y = config::load_yaml_text(b, "the config now");
  return diff(x, y, "");
}

}  // namespace mvcnet::train
