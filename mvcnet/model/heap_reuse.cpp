#include "mvcnet/model/heap_reuse.h"

#include <malloc.h>

#include <cstdlib>

namespace mvcnet::model {

void reuse_freed_heap_memory() {
  if (std::getenv("MALLOC_MMAP_THRESHOLD_")) return;
  // glibc before 2.35 refuses thresholds above 32 MiB (HEAP_MAX_SIZE / 2) and would keep
  // its default; setting only the trim threshold then would switch off its dynamic mmap
  // threshold and map more, not less.
  if (mallopt(M_MMAP_THRESHOLD, kHeapReuseThreshold) != 1 &&
      mallopt(M_MMAP_THRESHOLD, kGlibcMaxMmapThreshold) != 1)
    return;
  // Never trim: a training step frees gigabytes at its end, and glibc would hand back all
  // but the threshold (an int, at most 2 GiB) and fault the pages in again next step.
  if (!std::getenv("MALLOC_TRIM_THRESHOLD_")) mallopt(M_TRIM_THRESHOLD, -1);
}

}  // namespace mvcnet::model
