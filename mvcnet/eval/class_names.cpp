#include "mvcnet/eval/class_names.h"

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "mvcnet/data/nyu/class_maps.h"

namespace mvcnet::eval {

std::vector<std::string> class_names_from(const std::string& spec) {
  if (spec == "nyu13") return data::nyu::class_names(data::nyu::ClassSet::k13);
  if (spec == "nyu40") return data::nyu::class_names(data::nyu::ClassSet::k40);
  if (!std::filesystem::is_regular_file(spec))
    throw std::runtime_error("classes '" + spec + "': neither nyu13, nyu40 nor a file");
  std::ifstream f(spec);
  std::vector<std::string> names;
  for (std::string line; std::getline(f, line);) {
    const auto b = line.find_first_not_of(" \t\r"), e = line.find_last_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    names.push_back(line.substr(b, e - b + 1));
  }
  if (names.empty() || names.size() > 255)
    throw std::runtime_error(spec + ": a class file needs 1 to 255 names, one per line");
  return names;
}

}  // namespace mvcnet::eval
