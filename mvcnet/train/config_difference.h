#pragma once

#include <string>

namespace mvcnet::train {

// The first key (dotted) whose value differs between two resolved configs (YAML),
// ignoring train.iterations, as "key 'a.b': <a's value> in the run, <b's> now"; empty
// when they agree. A resumed run must be configured like the run it continues. A key
// added to the configs after `a` was written counts in `a` with the value runs had
// before it existed (train.memory_format: contiguous).
std::string config_difference(const std::string& a, const std::string& b);

}  // namespace mvcnet::train
