#include "stereo/core/cpu_allocator.h"

#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <mutex>
#include <unordered_map>

#include "io/base/check.h"

namespace igev::core {
namespace {

constexpr size_t kLargeThreshold = size_t{1} << 20;  // below: system allocator
constexpr size_t kGranule = size_t{64} << 10;        // large sizes are rounded up to 64 KiB
constexpr size_t kHugePage = size_t{2} << 20;
constexpr size_t kSmallAlignment = 64;

class CachingCpuAllocator final : public c10::Allocator {
 public:
  c10::DataPtr allocate(size_t nbytes) const override {
    void* ptr = Allocate(nbytes);
    return {ptr, ptr, &Deleter, c10::Device(c10::DeviceType::CPU)};
  }
  c10::DeleterFnPtr raw_deleter() const override { return &Deleter; }

  static CachingCpuAllocator& Get() {
    static CachingCpuAllocator* allocator = new CachingCpuAllocator();  // never destroyed: tensors may outlive main
    return *allocator;
  }

  void set_limit(int64_t limit) {
    std::lock_guard<std::mutex> lock(mutex_);
    limit_ = limit;
  }
  int64_t limit() {
    std::lock_guard<std::mutex> lock(mutex_);
    return limit_;
  }

  void Release() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [size, ptr] : free_) munmap(ptr, size);
    free_.clear();
    stats_.cached_bytes = 0;
  }

  CachingCpuAllocatorStats stats() {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  static void Deleter(void* ptr) { Get().Free(ptr); }

  // A fresh anonymous mapping of `size` bytes; from 2 MiB on it is 2 MiB-aligned and asks for
  // transparent huge pages (one fault per 2 MiB instead of 512). nullptr on failure.
  static void* Map(size_t size) {
    if (size < kHugePage) {
      void* p = mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      return p == MAP_FAILED ? nullptr : p;
    }
    void* raw = mmap(nullptr, size + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) return nullptr;
    const uintptr_t begin = reinterpret_cast<uintptr_t>(raw);
    const uintptr_t aligned = (begin + kHugePage - 1) & ~(uintptr_t{kHugePage} - 1);
    if (aligned > begin) munmap(raw, aligned - begin);
    const uintptr_t tail = aligned + size, end = begin + size + kHugePage;
    if (end > tail) munmap(reinterpret_cast<void*>(tail), end - tail);
    void* p = reinterpret_cast<void*>(aligned);
    madvise(p, size, MADV_HUGEPAGE);
    return p;
  }

  void* Allocate(size_t nbytes) const {
    auto* self = const_cast<CachingCpuAllocator*>(this);
    if (nbytes < kLargeThreshold) {
      void* ptr = nullptr;
      if (posix_memalign(&ptr, kSmallAlignment, std::max<size_t>(nbytes, 1)) != 0) throw std::bad_alloc();
      return ptr;
    }
    const size_t size = (nbytes + kGranule - 1) / kGranule * kGranule;
    {
      std::lock_guard<std::mutex> lock(self->mutex_);
      // Best fit, wasting at most an eighth (or one huge page) of the request.
      auto it = self->free_.lower_bound(size);
      if (it != self->free_.end() && it->first <= size + std::max(size / 8, kHugePage)) {
        void* ptr = it->second;
        const size_t block = it->first;
        self->free_.erase(it);
        self->live_[ptr] = block;
        self->stats_.cached_bytes -= static_cast<int64_t>(block);
        self->stats_.allocated_bytes += static_cast<int64_t>(block);
        ++self->stats_.hits;
        return ptr;
      }
    }
    void* ptr = Map(size);
    if (ptr == nullptr) {
      // Out of address space or memory: drop the cache and try once more.
      self->Release();
      ptr = Map(size);
      if (ptr == nullptr) throw std::bad_alloc();
    }
    std::lock_guard<std::mutex> lock(self->mutex_);
    self->live_[ptr] = size;
    self->stats_.allocated_bytes += static_cast<int64_t>(size);
    ++self->stats_.misses;
    return ptr;
  }

  void Free(void* ptr) {
    if (ptr == nullptr) return;
    std::unique_lock<std::mutex> lock(mutex_);
    const auto it = live_.find(ptr);
    if (it == live_.end()) {
      lock.unlock();
      std::free(ptr);  // a small block from posix_memalign
      return;
    }
    const size_t size = it->second;
    live_.erase(it);
    stats_.allocated_bytes -= static_cast<int64_t>(size);
    free_.emplace(size, ptr);
    stats_.cached_bytes += static_cast<int64_t>(size);
    // Over the limit: unmap the largest free blocks (they are the least likely to fit again).
    while (stats_.cached_bytes > limit_ && !free_.empty()) {
      auto last = std::prev(free_.end());
      munmap(last->second, last->first);
      stats_.cached_bytes -= static_cast<int64_t>(last->first);
      free_.erase(last);
    }
  }

  std::mutex mutex_;
  std::multimap<size_t, void*> free_;       // size -> block
  std::unordered_map<void*, size_t> live_;  // large blocks handed out
  CachingCpuAllocatorStats stats_;
  int64_t limit_ = int64_t{256} << 20;
};

int64_t DefaultLimit() { return int64_t{256} << 20; }

}  // namespace

void EnableCachingCpuAllocator(int64_t cache_limit_bytes) {
  THROW_CHECK_GE(cache_limit_bytes, 0) << "cache limit";
  CachingCpuAllocator& allocator = CachingCpuAllocator::Get();
  allocator.set_limit(cache_limit_bytes > 0 ? cache_limit_bytes : DefaultLimit());
  static std::once_flag once;
  std::call_once(once, [&] {
    // Priority above the default CPU allocator's (0).
    c10::SetCPUAllocator(&allocator, /*priority=*/10);
    // oneDNN's per-call scratchpads and the small tensors come from malloc: keep glibc from
    // returning freed memory to the system (and page-faulting it back in on the next call).
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
  });
}

void ReleaseCachedCpuMemory() { CachingCpuAllocator::Get().Release(); }

CachingCpuAllocatorStats GetCachingCpuAllocatorStats() { return CachingCpuAllocator::Get().stats(); }

}  // namespace igev::core
