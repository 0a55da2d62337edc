// The config reader (mvcnet/config): a base file, a file including it, --set
// assignments, then every getter on every key, and the final checks.
#include <functional>
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/config/config.h"

namespace {

using mvcnet::config::Section;

// Every kind of read of `key`; each may refuse (ConfigError), none may crash.
void read_all_ways(Section s, const std::string& key, int depth) {
  const std::vector<std::function<void()>> reads = {
      [&] { s.number(key, 1.0, -1e9, 1e9); },
      [&] { s.integer(key, 1, -1000000, 1000000); },
      [&] { s.boolean(key, false); },
      [&] { s.text(key, "x"); },
      [&] {
        s.choice(key, "a", {"a", "b"});
      },
      [&] { s.integers(key, {1}, 0, 100); },
      [&] { s.numbers(key, {1.0}, 0, 100); },
      [&] { s.texts(key, {"x"}); },
      [&] { (void)s.where(key); },
  };
  for (const auto& read : reads) try {
      read();
    } catch (const mvcnet::config::ConfigError&) {
    }
  if (depth > 1) return;  // deeper is the same code again, and slow under the sanitizers
  try {
    Section sub = s.section(key);
    for (const char* k : {"a", "lr", "train"}) read_all_ways(sub, k, depth + 1);
  } catch (const mvcnet::config::ConfigError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const auto parts = fuzz::parts_of(data, size, 4);
  fuzz::write_file("config/sub/base.yaml", parts[0]);
  const auto top = fuzz::write_file("config/top.yaml", parts[1]);
  try {
    auto c = config::Config::load(top);
    std::string sets = parts[2];
    for (size_t begin = 0; begin <= sets.size();) {
      const size_t end = std::min(sets.find('\n', begin), sets.size());
      try {
        c.set(sets.substr(begin, end - begin));
      } catch (const config::ConfigError&) {
      }
      begin = end + 1;
    }
    auto root = c.root();
    for (const char* k : {"a", "b", "base", "train", "model", "lr"}) read_all_ways(root, k, 0);
    (void)c.to_yaml();
    c.check_all_read();
  } catch (const config::ConfigError&) {
  }
  return 0;
}
