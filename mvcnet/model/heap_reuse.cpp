#include "mvcnet/model/heap_reuse.h"

#include <malloc.h>

#include <cstdlib>

namespace mvcnet::model {

void reuse_freed_heap_memory() {
  if (!std::getenv("MALLOC_MMAP_THRESHOLD_")) mallopt(M_MMAP_THRESHOLD, kHeapReuseThreshold);
  if (!std::getenv("MALLOC_TRIM_THRESHOLD_")) mallopt(M_TRIM_THRESHOLD, kHeapReuseThreshold);
}

}  // namespace mvcnet::model
