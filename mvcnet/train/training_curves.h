#pragma once

#include <string>

#include "mvcnet/train/training_checkpoint.h"

namespace mvcnet::train {

// curves.png: training loss, and training / validation accuracy over the iterations.
void write_training_curves(const TrainingProgress& progress, const std::string& path);

}  // namespace mvcnet::train
