// A caching CPU allocator for LibTorch.
//
// Why: the networks allocate hundreds of tensors of tens of MB per forward. glibc serves blocks of
// more than 32 MB (and, once freed, many smaller ones) with fresh mmap()s, so every such tensor
// first page-faults its memory in, zero-filled, 4 KiB at a time. On the project's VMs a page fault
// costs ~14 µs: an element-wise op on a fresh 52 MB tensor took 0.17 s against 3.5 ms into a reused
// buffer. This allocator maps large blocks 2 MiB-aligned with transparent huge pages requested
// (one fault per 2 MiB: touching a fresh 52 MB block then takes 4 ms instead of 180 ms), and keeps
// a bounded set of freed blocks (best fit, at most 1/8 wasted) to hand out again without faults
// or zero-filling. Peak memory grows by at most the cache bound. It also raises glibc's mmap and
// trim thresholds (mallopt) so that oneDNN's per-call scratchpads are reused rather than faulted in.
//
// It is process-wide (c10::SetCPUAllocator) and opt-in: programs that run the networks on CPU
// should call EnableCachingCpuAllocator() once at start-up, next to SetNumThreads(). Tensors
// allocated before the switch keep their own deleters, so enabling it late is safe.
#pragma once

#include <cstddef>
#include <cstdint>

namespace igev::core {

struct CachingCpuAllocatorStats {
  int64_t cached_bytes = 0;     // held in the cache, free for reuse
  int64_t allocated_bytes = 0;  // large blocks currently handed out
  int64_t hits = 0;             // large allocations served from the cache
  int64_t misses = 0;           // large allocations that needed a new mapping
};

// Installs the caching allocator as LibTorch's CPU allocator (idempotent). Blocks smaller than
// 1 MiB go to the system allocator. cache_limit_bytes bounds the memory kept while free
// (0 = the default, 256 MiB).
void EnableCachingCpuAllocator(int64_t cache_limit_bytes = 0);

// Returns every cached block to the system.
void ReleaseCachedCpuMemory();

CachingCpuAllocatorStats GetCachingCpuAllocatorStats();

}  // namespace igev::core
