// A small thread pool loop for the torch-free code (fusion, evaluation): LibTorch has its own
// (at::parallel_for), and the torch-free libraries must not depend on it.
#pragma once

#include <cstddef>
#include <functional>

namespace igev {

// `requested` threads, or all cores for requested <= 0 (at least 1).
int ResolveThreads(int requested);

// Runs fn(index, thread) for every index in [0, n) on up to num_threads threads (the calling thread
// is thread 0); indices are handed out one at a time, so uneven work balances itself. The first
// exception stops the handing out and is rethrown in the caller once every thread has finished.
void ParallelFor(int n, int num_threads, const std::function<void(int index, int thread)>& fn);

// Runs fn(begin, end) over [0, n) in chunks of `chunk` (the last may be shorter) on up to
// num_threads threads, through ParallelFor; one thread or one chunk runs fn(0, n) inline.
void ParallelForChunks(size_t n, int num_threads, size_t chunk,
                       const std::function<void(size_t begin, size_t end)>& fn);

}  // namespace igev
