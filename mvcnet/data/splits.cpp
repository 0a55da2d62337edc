#include "mvcnet/data/splits.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "mvcnet/config/yaml_file.h"
#include "mvcnet/data/sequence_dataset.h"
#include "mvcnet/io/sequence_file.h"

namespace mvcnet::data {

std::vector<std::string> split_sequence_files(const std::vector<std::string>& inputs,
                                              const std::string& split) {
  namespace fs = std::filesystem;
  if (split.empty()) return SequenceDataset::find_sequence_files(inputs);
  std::vector<std::string> files;
  for (const auto& in : inputs) {
    const fs::path list = fs::path(in) / "splits.yaml";
    if (!fs::is_regular_file(list))
      throw std::runtime_error(in + ": split '" + split + "' asked for but there is no " +
                               list.string());
    YAML::Node doc;
    try {
      doc = config::load_yaml_file(list);
    } catch (const config::YamlError& e) {
      throw std::runtime_error(e.what());
    }
    const YAML::Node& d = doc;
    if (!d.IsMap() || !d[split] || !d[split].IsSequence())
      throw std::runtime_error(list.string() + ": has no list of scenes named '" + split + "'");
    for (const auto& scene : d[split]) {
      const fs::path dir = fs::path(in) / scene.as<std::string>();
      if (!fs::is_directory(dir / "sequences"))
        throw std::runtime_error(list.string() + ": scene '" + scene.as<std::string>() +
                                 "' of split '" + split + "' has no " +
                                 (dir / "sequences").string());
      const auto found = SequenceDataset::find_sequence_files({dir.string()});
      files.insert(files.end(), found.begin(), found.end());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::string> scene_sequence_files(const std::vector<std::string>& files,
                                              const std::string& scene, const std::string& option) {
  namespace fs = std::filesystem;
  std::vector<std::string> kept;
  std::set<std::string> scenes;
  for (const auto& f : files) {
    std::error_code ec;
    const auto name =
        fs::weakly_canonical(io::read_sequence(f, /*check_files=*/false).dataset_dir, ec)
            .filename()
            .string();
    scenes.insert(name);
    if (name == scene) kept.push_back(f);
  }
  if (kept.empty()) {
    std::string names;
    for (const auto& n : scenes) names += " " + n;
    throw std::runtime_error(option + " " + scene + ": not among the sequences' scenes:" +
                             (names.empty() ? std::string(" (none)") : names));
  }
  return kept;
}

}  // namespace mvcnet::data
