#include "mvcnet/config/config.h"

#include "mvcnet/config/yaml_file.h"

#include <cmath>
#include <filesystem>
#include <functional>
#include <sstream>

namespace mvcnet::config {
namespace {

namespace fs = std::filesystem;

std::string join(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

std::string describe(const YAML::Node& n) {
  // A key written without a value (`key:`, `~`, `--set key=`) is refused like any wrong
  // value, never taken as "use the default": remove the key for that.
  if (!n.IsDefined() || n.IsNull())
    return "nothing (an empty value; remove the key to use the default)";
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  return "a mapping";
}

using Origins = std::map<std::string, std::string>;

// The origins of `node`'s paths taken from `from` (fallback `file`) into `to`.
void carry(const YAML::Node& node, const std::string& path, const Origins& from,
           const std::string& file, Origins& to) {
  const auto o = from.find(path);
  to[path] = o == from.end() ? file : o->second;
  if (node.IsMap())
    for (const auto& kv : node) carry(kv.second, join(path, kv.first.Scalar()), from, file, to);
}

// Overlays `top` (whose paths came from `top_origin`) on `base`: mappings merge key by
// key, anything else replaces, and the origins follow the values.
void overlay(YAML::Node base, const YAML::Node& top, const std::string& path,
             const Origins& top_origin, const std::string& file, Origins& origin) {
  for (const auto& kv : top) {
    const std::string key = kv.first.Scalar(), sub = join(path, key);
    if (kv.second.IsMap() && base[key] && base[key].IsMap()) {
      overlay(base[key], kv.second, sub, top_origin, file, origin);
    } else {
      base[key] = YAML::Clone(kv.second);
      carry(kv.second, sub, top_origin, file, origin);
    }
  }
}

// The merged tree of `file` and its bases, with every path's origin.
YAML::Node load_merged(const fs::path& file, std::vector<fs::path>& stack, Origins& origin) {
  const std::string name = file.string();
  if (!fs::is_regular_file(file)) throw ConfigError(name + ": config file not found");
  for (const auto& f : stack)
    if (fs::equivalent(f, file)) throw ConfigError(name + ": includes itself (base cycle)");
  YAML::Node doc;
  try {
    doc = load_yaml_file(file);
  } catch (const YamlError& e) {
    throw ConfigError(e.what());
  }
  if (doc.IsNull()) doc = YAML::Node(YAML::NodeType::Map);
  if (!doc.IsMap()) throw ConfigError(name + ": the top level must be a mapping of keys");
  stack.push_back(file);
  YAML::Node merged(YAML::NodeType::Map);
  const YAML::Node& const_doc = doc;
  if (const YAML::Node base = const_doc["base"]) {
    std::vector<std::string> bases;
    if (base.IsScalar())
      bases.push_back(base.Scalar());
    else if (base.IsSequence())
      for (const auto& b : base) {
        if (!b.IsScalar()) throw ConfigError(name + ": key 'base' must list file names");
        bases.push_back(b.Scalar());
      }
    else
      throw ConfigError(name + ": key 'base' must be a file name or a list of them");
    for (const auto& b : bases) {
      const fs::path p = fs::path(b).is_absolute() ? fs::path(b) : file.parent_path() / b;
      Origins base_origin;
      const YAML::Node tree = load_merged(p, stack, base_origin);
      overlay(merged, tree, "", base_origin, p.string(), origin);
    }
  }
  YAML::Node own(YAML::NodeType::Map);
  for (const auto& kv : doc)
    if (kv.first.Scalar() != "base") own[kv.first.Scalar()] = kv.second;
  overlay(merged, own, "", {}, name, origin);
  stack.pop_back();
  return merged;
}

template <class T>
bool convert(const YAML::Node& n, T& out) {
  if (!n.IsScalar()) return false;
  try {
    out = n.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

template <class T>
std::string range_text(T lo, T hi) {
  std::ostringstream s;
  s << "[" << lo << ", " << hi << "]";
  return s.str();
}

}  // namespace

Config Config::load(const std::string& path) {
  Config c;
  c.state_ = std::make_shared<State>();
  c.state_->file = path;
  std::vector<fs::path> stack;
  c.state_->tree = load_merged(fs::path(path), stack, c.state_->origin);
  return c;
}

Config Config::empty(const std::string& name) {
  Config c;
  c.state_ = std::make_shared<State>();
  c.state_->file = name;
  c.state_->tree = YAML::Node(YAML::NodeType::Map);
  return c;
}

void Config::set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set '" + assignment + "': expected key=value (e.g. train.lr=0.01)");
  const std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  YAML::Node value;
  try {
    value = load_yaml_text(text, "--set '" + assignment + "': the value");
  } catch (const YamlError& e) {
    throw ConfigError(e.what());
  }
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) {
    if (p.empty()) throw ConfigError("--set '" + assignment + "': empty key component");
    parts.push_back(p);
  }
  // Built from the leaf up (assigning to a YAML::Node writes through its reference).
  YAML::Node top = value;
  for (size_t i = parts.size(); i-- > 0;) {
    YAML::Node m(YAML::NodeType::Map);
    m[parts[i]] = top;
    top.reset(m);
  }
  overlay(state_->tree, top, "", {}, "--set " + assignment, state_->origin);
}

Section Config::root() { return Section(state_, state_->tree, ""); }

void Config::check_all_read() const {
  std::vector<std::string> errors;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n,
                                                                        const std::string& path) {
    for (const auto& kv : n) {
      const std::string sub = join(path, kv.first.Scalar());
      if (!state_->read.count(sub)) {
        const auto o = state_->origin.find(sub);
        std::string msg =
            (o == state_->origin.end() ? state_->file : o->second) + ": unknown key '" + sub + "'";
        const auto k = state_->known.find(path);
        if (k != state_->known.end() && !k->second.empty()) {
          msg += " (known here:";
          for (const auto& name : k->second) msg += " " + name;
          msg += ")";
        } else if (!path.empty()) {
          msg += " ('" + path + "' takes no keys here)";
        }
        errors.push_back(msg);
      } else if (kv.second.IsMap()) {
        walk(kv.second, sub);
      }
    }
  };
  walk(state_->tree, "");
  if (errors.empty()) return;
  std::string all = errors.front();
  for (size_t i = 1; i < errors.size(); ++i) all += "\n" + errors[i];
  throw ConfigError(all);
}

std::string Config::to_yaml() const {
  YAML::Emitter out;
  out << state_->tree;
  return std::string(out.c_str()) + "\n";
}

Section::Section(std::shared_ptr<Config::State> state, YAML::Node node, std::string path)
    : state_(std::move(state)), node_(node), path_(std::move(path)) {}

bool Section::has(const std::string& key) const {
  const YAML::Node& map = node_;
  return map.IsMap() && map[key].IsDefined();
}

YAML::Node Section::lookup(const std::string& key, const YAML::Node* fallback) {
  state_->known[path_].insert(key);
  if (fallback) state_->fallbacks[join(path_, key)] = *fallback;
  // A missing section reads as empty: every key in it is missing (undefined), not null.
  if (!node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node& map = node_;  // const access: a lookup must not insert the key
  YAML::Node n = map[key];
  if (n.IsDefined()) state_->read.insert(join(path_, key));
  return n;
}

std::string Section::where(const std::string& key) const {
  const std::string p = join(path_, key);
  auto o = state_->origin.find(p);
  return (o == state_->origin.end() ? state_->file : o->second) + ": key '" + p + "'";
}

void Section::fail(const std::string& key, const std::string& expected,
                   const YAML::Node& got) const {
  throw ConfigError(where(key) + " must be " + expected + ", got " + describe(got));
}

double Section::number(const std::string& key, double fallback, double lo, double hi) {
  const YAML::Node given(fallback), n = lookup(key, &given);
  if (!n.IsDefined()) return fallback;
  double v;
  if (!convert(n, v) || !std::isfinite(v) || v < lo || v > hi)
    fail(key, "a number in " + range_text(lo, hi), n);
  return v;
}

int Section::integer(const std::string& key, int fallback, int lo, int hi) {
  const YAML::Node given(fallback), n = lookup(key, &given);
  if (!n.IsDefined()) return fallback;
  long long v;
  if (!convert(n, v) || v < lo || v > hi) fail(key, "an integer in " + range_text(lo, hi), n);
  return int(v);
}

bool Section::boolean(const std::string& key, bool fallback) {
  const YAML::Node given(fallback), n = lookup(key, &given);
  if (!n.IsDefined()) return fallback;
  bool v;
  if (!convert(n, v)) fail(key, "true or false", n);
  return v;
}

std::string Section::text(const std::string& key, const std::string& fallback) {
  const YAML::Node given(fallback), n = lookup(key, &given);
  if (!n.IsDefined()) return fallback;
  if (!n.IsScalar()) fail(key, "a string", n);
  return n.Scalar();
}

std::string Section::choice(const std::string& key, const std::string& fallback,
                            const std::vector<std::string>& allowed) {
  const std::string v = text(key, fallback);
  for (const auto& a : allowed)
    if (v == a) return v;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  fail(key, "one of " + list, YAML::Node(v));
}

std::vector<int> Section::integers(const std::string& key, const std::vector<int>& fallback, int lo,
                                   int hi) {
  const YAML::Node given(fallback), n = lookup(key, &given);
  if (!n.IsDefined()) return fallback;
  const std::string expected = "a list of integers in " + range_text(lo, hi);
  if (!n.IsSequence() || n.size() == 0) fail(key, expected, n);
  std::vector<int> out;
  for (const auto& e : n) {
    long long v;
    if (!convert(e, v) || v < lo || v > hi) fail(key, expected, e);
    out.push_back(int(v));
  }
  return out;
}

std::vector<double> Section::numbers(const std::string& key, const std::vector<double>& fallback,
                                     double lo, double hi) {
  const YAML::Node given(fallback), n = lookup(key, &given);
  if (!n.IsDefined()) return fallback;
  const std::string expected = "a list of numbers in " + range_text(lo, hi);
  if (!n.IsSequence() || n.size() == 0) fail(key, expected, n);
  std::vector<double> out;
  for (const auto& e : n) {
    double v;
    if (!convert(e, v) || !std::isfinite(v) || v < lo || v > hi) fail(key, expected, e);
    out.push_back(v);
  }
  return out;
}

std::vector<std::string> Section::texts(const std::string& key,
                                        const std::vector<std::string>& fallback) {
  const YAML::Node given(fallback), n = lookup(key, &given);
  if (!n.IsDefined()) return fallback;
  if (!n.IsSequence()) fail(key, "a list of strings", n);
  std::vector<std::string> out;
  for (const auto& e : n) {
    if (!e.IsScalar()) fail(key, "a list of strings", e);
    out.push_back(e.Scalar());
  }
  return out;
}

Section Section::section(const std::string& key) {
  YAML::Node n = lookup(key, nullptr);
  if (!n.IsDefined())
    return Section(state_, YAML::Node(YAML::NodeType::Undefined), join(path_, key));
  if (!n.IsMap()) fail(key, "a mapping of keys", n);
  return Section(state_, n, join(path_, key));
}

}  // namespace mvcnet::config
