#include "mvcnet/eval/class_names.h"

#include <filesystem>
#include <fstream>
#include <map>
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
  std::map<std::string, int> line_of;
  int number = 0;
  for (std::string line; std::getline(f, line);) {
    ++number;
    const auto b = line.find_first_not_of(" \t\r"), e = line.find_last_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    const std::string name = line.substr(b, e - b + 1);
    // Names are keys of the JSON reports and cells of their markdown tables.
    for (const unsigned char c : name)
      if (c < 0x20 || c == 0x7f || c == '|')
        throw std::runtime_error(spec + ":" + std::to_string(number) + ": class name '" + name +
                                 "' holds a control character or '|' (names are report keys "
                                 "and table cells)");
    if (const auto [at, fresh] = line_of.emplace(name, number); !fresh)
      throw std::runtime_error(spec + ":" + std::to_string(number) + ": class name '" + name +
                               "' is given twice (lines " + std::to_string(at->second) + " and " +
                               std::to_string(number) + ")");
    names.push_back(name);
  }
  if (names.empty() || names.size() > 255)
    throw std::runtime_error(spec + ": a class file needs 1 to 255 names, one per line");
  return names;
}

}  // namespace mvcnet::eval
