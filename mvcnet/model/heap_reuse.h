// Keeps freed tensor memory in the process heap. glibc serves every allocation above its
// mmap threshold (32 MiB at most) with fresh pages and returns them on free, so each
// forward pass pays the kernel zeroing its activations' pages again (what that costs a
// training step and a fusion forward pass: README, Benchmarks). jemalloc and tcmalloc
// reuse freed memory by design; this sets glibc to do the same.
#pragma once

namespace mvcnet::model {

// Raises glibc's mmap and trim thresholds to kHeapReuseThreshold. Call once at the start
// of a process that runs networks (mvcnet-train, mvcnet-fuse, the benchmarks' "as users run
// it" cases). Values in MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_ are left alone.
void reuse_freed_heap_memory();

// 1 GiB: above every single activation of a full-width 320x240 batch of 8 views
// (8 x 64 x 240 x 320 floats = 157 MiB), below what would pin a meaningful share of RAM.
inline constexpr int kHeapReuseThreshold = 1 << 30;

}  // namespace mvcnet::model
