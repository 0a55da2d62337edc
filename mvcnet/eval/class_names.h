#pragma once

#include <string>
#include <vector>

namespace mvcnet::eval {

// "nyu13", "nyu40", or a text file with one class name per line (labels 1..K in order;
// blank lines and '#' comments skipped; each name once, without control characters or
// '|'). Errors name the file and the line.
std::vector<std::string> class_names_from(const std::string& spec);

}  // namespace mvcnet::eval
