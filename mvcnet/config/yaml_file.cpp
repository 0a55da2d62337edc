#include "mvcnet/config/yaml_file.h"

#include <fstream>
#include <map>
#include <sstream>

namespace mvcnet::config {
namespace {

std::string key_text(const YAML::Node& key) {
  if (key.IsScalar()) return key.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << key;
  return e.c_str();
}

std::string key_path(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

void check(const YAML::Node& node, const std::string& path, const std::string& origin) {
  if (node.IsSequence()) {
    size_t i = 0;
    for (const auto& item : node) check(item, path + "[" + std::to_string(i++) + "]", origin);
    return;
  }
  if (!node.IsMap()) return;
  std::map<std::string, int> seen;  // key -> its first line (1-based)
  for (const auto& kv : node) {
    const std::string key = key_text(kv.first);
    const int line = kv.first.Mark().line + 1;
    const auto [it, fresh] = seen.emplace(key, line);
    if (!fresh)
      throw YamlError(origin + ": key '" + key_path(path, key) + "' is given twice (lines " +
                      std::to_string(it->second) + " and " + std::to_string(line) +
                      "); remove one");
    check(kv.first, key_path(path, key), origin);
    check(kv.second, key_path(path, key), origin);
  }
}

}  // namespace

void check_unique_keys(const YAML::Node& node, const std::string& origin) {
  check(node, "", origin);
}

YAML::Node load_yaml_text(const std::string& text, const std::string& origin) {
  YAML::Node doc;
  try {
    doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw YamlError(origin + ": not valid YAML: " + e.what());
  }
  check_unique_keys(doc, origin);
  return doc;
}

YAML::Node load_yaml_file(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw YamlError(name + ": is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw YamlError(name + ": cannot be read (missing or no permission)");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw YamlError(name + ": read failed");
  return load_yaml_text(text.str(), name);
}

}  // namespace mvcnet::config
