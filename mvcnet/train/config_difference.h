#pragma once

#include <string>

namespace mvcnet::train {

// The first key (dotted) whose value differs between two resolved configs (YAML),
// ignoring train.iterations, as "key 'a.b'"; empty when they agree. A resumed run
// must be configured like the run it continues.
std::string config_difference(const std::string& a, const std::string& b);

}  // namespace mvcnet::train
