#include "mvcnet/train/early_stopping.h"

#include <stdexcept>

namespace mvcnet::train {

std::string to_string(StopReason r) {
  switch (r) {
    case StopReason::kRunning:
      return "";
    case StopReason::kFixed:
      return "fixed";
    case StopReason::kPlateau:
      return "plateau";
    case StopReason::kCap:
      return "cap";
  }
  return "";
}

StopReason stop_reason_from_string(const std::string& s) {
  for (auto r : {StopReason::kRunning, StopReason::kFixed, StopReason::kPlateau, StopReason::kCap})
    if (to_string(r) == s) return r;
  throw std::invalid_argument("stop reason must be fixed, plateau or cap; got '" + s + "'");
}

bool observe(const StoppingRule& rule, StoppingState& state, int64_t iteration, double score) {
  const bool first = state.best < 0;
  const bool best = first || score > state.best;
  if (best) state.best = score, state.best_iteration = iteration;
  if (first || score > state.reference + rule.min_delta) {
    state.reference = score;
    state.stale = 0;
  } else {
    ++state.stale;
  }
  return best;
}

bool exhausted(const StoppingRule& rule, const StoppingState& state) {
  return rule.patience > 0 && state.stale >= rule.patience;
}

}  // namespace mvcnet::train
