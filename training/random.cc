#include "training/random.h"

#include <numeric>

#include "io/base/check.h"

namespace igev::training {
namespace {

uint64_t Mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

Rng Rng::For(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  uint64_t h = Mix(seed + 0x9e3779b97f4a7c15ULL);
  h = Mix(h ^ (a + 0x632be59bd9b4e019ULL));
  h = Mix(h ^ (b + 0x85ebca6b27d4eb4fULL));
  h = Mix(h ^ (c + 0xc2b2ae3d27d4eb4fULL));
  return Rng(h);
}

uint64_t Rng::Next() {
  state_ += 0x9e3779b97f4a7c15ULL;
  return Mix(state_);
}

int64_t Rng::Int(int64_t lo, int64_t hi) {
  THROW_CHECK_LT(lo, hi) << "Rng::Int needs lo < hi";
  const uint64_t range = static_cast<uint64_t>(hi - lo);
  // Rejection sampling: unbiased for every range.
  const uint64_t limit = UINT64_MAX - UINT64_MAX % range;
  uint64_t x = Next();
  while (x >= limit) x = Next();
  return lo + static_cast<int64_t>(x % range);
}

std::vector<int> Rng::Sample(int n, int k) {
  THROW_CHECK(k >= 0 && k <= n) << "cannot sample " << k << " of " << n;
  std::vector<int> pool(n);
  std::iota(pool.begin(), pool.end(), 0);
  for (int i = 0; i < k; ++i) std::swap(pool[i], pool[Int(i, n)]);
  pool.resize(k);
  return pool;
}

std::vector<int64_t> Rng::Permutation(int64_t n) {
  std::vector<int64_t> p(n);
  std::iota(p.begin(), p.end(), 0);
  for (int64_t i = n - 1; i > 0; --i) std::swap(p[i], p[Int(0, i + 1)]);
  return p;
}

}  // namespace igev::training
