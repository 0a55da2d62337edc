// Training to convergence (issue 28; the paper trains "until convergence", Sec. V): the
// validation mIoU every train.val_every iterations; a score counts as an improvement when
// it beats the best so far by more than train.early_stop_min_delta (Keras' EarlyStopping
// rule, so "best" and "improved" are one notion; with 0, any gain, as before); after
// train.early_stop_patience validations in a row without one the run stops and exports the best
// checkpoint. train.iterations stays the cap. Patience 0 is the fixed-iteration schedule.
#pragma once

#include <cstdint>
#include <string>

namespace mvcnet::train {

struct StoppingRule {
  int64_t patience = 0;  // validations without improvement before stopping; 0 = never
  double min_delta = 0;  // the least mIoU gain (fraction, 0.005 = half a point) that counts
};

struct StoppingState {
  double best = -1;  // best validation mIoU so far (-1: none yet): the checkpoint kept
  int64_t best_iteration = 0;
  double reference = -1;  // the score of the last improvement (min_delta counted from it)
  int64_t stale = 0;      // validations since the last improvement
};

// Why a run ended: it ran its fixed iterations (no stopping rule), ran out of patience,
// or reached the cap train.iterations while still improving.
enum class StopReason { kRunning, kFixed, kPlateau, kCap };
std::string to_string(StopReason r);
StopReason stop_reason_from_string(const std::string& s);  // "" is kRunning

// Records the validation score at `iteration`; true when it is the new best (to keep).
bool observe(const StoppingRule& rule, StoppingState& state, int64_t iteration, double score);
// The rule says stop: patience > 0 and that many validations since the last improvement.
bool exhausted(const StoppingRule& rule, const StoppingState& state);

}  // namespace mvcnet::train
