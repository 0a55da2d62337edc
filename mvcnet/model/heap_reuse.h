// Keeps freed tensor memory in the process heap. glibc serves every allocation above its
// mmap threshold (32 MiB at most) with fresh pages and returns them on free, so each
// forward pass pays the kernel zeroing its activations' pages again (what that costs a
// training step and a fusion forward pass: docs/benchmarks.md). jemalloc and tcmalloc
// reuse freed memory by design; this sets glibc to do the same.
#pragma once

namespace mvcnet::model {

// Raises glibc's mmap threshold to kHeapReuseThreshold and stops it trimming the heap
// (the process keeps its peak memory for reuse). Call once at the start of a process
// that runs networks (mvcnet-train, mvcnet-fuse, the benchmarks' "as users run it"
// cases). MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_ in the environment win.
void reuse_freed_heap_memory();

// 1 GiB (mallopt takes an int): above every single activation of a full-width 320x240 batch of 8
// views (8 x 64 x 240 x 320 floats = 157 MiB), below what would pin a meaningful share of RAM.
inline constexpr int kHeapReuseThreshold = 1 << 30;  // the mmap threshold
// The largest mmap threshold glibc before 2.35 accepts (HEAP_MAX_SIZE / 2 on 64 bits).
inline constexpr int kGlibcMaxMmapThreshold = 32 << 20;

}  // namespace mvcnet::model
