#include "fusion/view_cache.h"

#include <algorithm>

#include "io/base/check.h"

namespace igev::fusion {

int64_t ViewMaps::Bytes() const {
  return static_cast<int64_t>(depth.total() * depth.elemSize()) +
         static_cast<int64_t>(confidence.total() * confidence.elemSize());
}

ViewCache::ViewCache(Loader loader, int max_entries, int64_t max_bytes)
    : loader_(std::move(loader)), max_entries_(max_entries), max_bytes_(max_bytes) {
  THROW_CHECK(loader_ != nullptr);
  THROW_CHECK_GE(max_entries_, 1);
  THROW_CHECK_GE(max_bytes_, 0);
}

std::shared_ptr<const ViewMaps> ViewCache::Get(int view_index) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = entries_.find(view_index);
    if (it != entries_.end()) {
      ++stats_.hits;
      order_.splice(order_.begin(), order_, it->second.position);
      return it->second.maps;
    }
    ++stats_.misses;
  }
  std::shared_ptr<const ViewMaps> maps = loader_(view_index);
  THROW_CHECK(maps != nullptr);
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = entries_.find(view_index);
  if (it != entries_.end()) return it->second.maps;  // another thread loaded it meanwhile
  order_.push_front(view_index);
  entries_[view_index] = Entry{maps, order_.begin()};
  bytes_ += maps->Bytes();
  EvictLocked();
  stats_.peak_bytes = std::max(stats_.peak_bytes, bytes_);
  stats_.peak_entries = std::max(stats_.peak_entries, static_cast<int>(entries_.size()));
  return maps;
}

void ViewCache::EvictLocked() {
  while (entries_.size() > 1 &&
         (static_cast<int>(entries_.size()) > max_entries_ || bytes_ > max_bytes_)) {
    const int victim = order_.back();
    order_.pop_back();
    auto it = entries_.find(victim);
    bytes_ -= it->second.maps->Bytes();
    entries_.erase(it);
    ++stats_.evictions;
  }
}

void ViewCache::Clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.clear();
  order_.clear();
  bytes_ = 0;
}

ViewCacheStats ViewCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace igev::fusion
