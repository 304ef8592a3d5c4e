#include "io/base/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace igev {

int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void ParallelFor(int n, int num_threads, const std::function<void(int, int)>& fn) {
  num_threads = std::min(num_threads, n);
  if (num_threads <= 1) {
    for (int i = 0; i < n; ++i) fn(i, 0);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](int thread) {
    try {
      for (int i = next++; i < n; i = next++) fn(i, thread);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < num_threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

void ParallelForChunks(size_t n, int num_threads, size_t chunk,
                       const std::function<void(size_t begin, size_t end)>& fn) {
  if (n == 0) return;
  chunk = std::max<size_t>(1, chunk);
  const size_t num_chunks = (n + chunk - 1) / chunk;
  if (std::min<size_t>(std::max(1, num_threads), num_chunks) == 1) {
    fn(0, n);
    return;
  }
  ParallelFor(static_cast<int>(num_chunks), num_threads,
              [&](int c, int) { fn(c * chunk, std::min(n, (static_cast<size_t>(c) + 1) * chunk)); });
}

}  // namespace igev
