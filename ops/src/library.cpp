// Owns the "mvcnet" operator namespace. Each op adds its schema with
// TORCH_LIBRARY_FRAGMENT in its own file; a second TORCH_LIBRARY(mvcnet, ...) anywhere
// (for example a stale copy of this library loaded twice) fails loudly at load time.
#include <torch/library.h>

TORCH_LIBRARY(mvcnet, m) {}
