// The synthetic world the tests and benchmarks run on (mvcnet-synth's writer), written
// once per process and name into a fresh temporary folder. The folder carries the
// process id, since ctest runs tests in parallel processes, and is removed at exit.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>

#include "mvcnet/data/synth/dataset_writer.h"

namespace mvcnet::test {

// `scenes` rooms of `frames` frames at width x height, from `seed`, without progress bars.
inline data::synth::DatasetOptions world_options(int scenes, int frames, int width, int height,
                                                 uint64_t seed) {
  data::synth::DatasetOptions o;
  o.scenes = scenes;
  o.frames = frames;
  o.width = width;
  o.height = height;
  o.seed = seed;
  o.progress = false;
  return o;
}

// The world of `options` (its `out` is ignored) under the name `name`.
inline const std::filesystem::path& synthetic_world(const std::string& name,
                                                    data::synth::DatasetOptions options) {
  struct Worlds {
    std::map<std::string, std::filesystem::path> dirs;
    ~Worlds() {
      std::error_code ignored;
      for (const auto& [n, dir] : dirs) std::filesystem::remove_all(dir, ignored);
    }
  };
  static Worlds worlds;
  auto it = worlds.dirs.find(name);
  if (it != worlds.dirs.end()) return it->second;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("mvcnet_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  options.out = dir.string();
  data::synth::write_dataset(options);
  return worlds.dirs.emplace(name, dir).first->second;
}

}  // namespace mvcnet::test
