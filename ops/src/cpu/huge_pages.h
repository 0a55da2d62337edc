// Large outputs are fresh mmap'ed memory under glibc's default allocator (every block
// above 32 MiB), and touching them page by page costs more than the kernels that fill
// them. Where transparent huge pages are in "madvise" mode, asking for them on the
// output's aligned interior before the first write cuts the page faults by 512x (the
// same idea as PyTorch 2's THP_MEM_ALLOC_ENABLE). Harmless where THP is off or
// "always", and for memory the allocator reuses.
#pragma once

#include <ATen/ATen.h>

#include <cstdint>

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace mvcnet::ops::detail {

inline void advise_huge_pages(const at::Tensor& t) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  const size_t bytes = t.numel() * t.element_size();
  if (bytes < 2 * kHuge) return;
  const auto begin = reinterpret_cast<uintptr_t>(t.data_ptr());
  const uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1), last = (begin + bytes) & ~(kHuge - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)t;
#endif
}

}  // namespace mvcnet::ops::detail
