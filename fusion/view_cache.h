// A thread-safe LRU cache of per-view maps (depth, optional confidence) so that fusion of hundreds
// of views never holds every depth map: each reference view needs itself and its <= 10 sources, and
// pair.txt neighbours are usually close in the visiting order, so a small cache serves most reads.
#pragma once

#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>

#include <opencv2/core.hpp>

namespace igev::fusion {

// What fusion loads for one view.
struct ViewMaps {
  cv::Mat depth;       // CV_32FC1
  cv::Mat confidence;  // CV_32FC1 of the depth's size, or empty
  int64_t Bytes() const;
};

struct ViewCacheStats {
  int64_t hits = 0;
  int64_t misses = 0;      // = loads
  int64_t evictions = 0;
  int64_t peak_bytes = 0;  // largest total held by the cache (entries still in use elsewhere not counted)
  int peak_entries = 0;
};

class ViewCache {
 public:
  using Loader = std::function<std::shared_ptr<const ViewMaps>(int view_index)>;

  // Keeps at most `max_entries` views and `max_bytes` bytes (whichever is hit first; the most recent
  // entry is always kept). Entries handed out stay valid while the caller holds the shared_ptr even
  // after eviction, so the real peak is the cache plus the maps of the views being processed.
  ViewCache(Loader loader, int max_entries, int64_t max_bytes);

  // Returns the maps of `view_index`, loading them on a miss. The loader runs outside the lock, so
  // two threads may load the same view at once; the first result to arrive is kept.
  std::shared_ptr<const ViewMaps> Get(int view_index);
  void Clear();
  ViewCacheStats stats() const;

 private:
  void EvictLocked();

  Loader loader_;
  int max_entries_;
  int64_t max_bytes_;
  mutable std::mutex mutex_;
  std::list<int> order_;  // most recent first
  struct Entry {
    std::shared_ptr<const ViewMaps> maps;
    std::list<int>::iterator position;
  };
  std::unordered_map<int, Entry> entries_;
  int64_t bytes_ = 0;
  ViewCacheStats stats_;
};

}  // namespace igev::fusion
