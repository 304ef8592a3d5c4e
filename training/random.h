// Deterministic random numbers for training: every random choice of a step (which samples, which
// source views, the depth scale, colour jitter, crops) is drawn from a generator derived from
// (seed, step, sample slot) alone, so a run resumed at step N draws exactly what the uninterrupted
// run would have drawn, with no generator state to save. Distributions are written out on top of
// SplitMix64 (std::uniform_*_distribution differ between standard libraries).
#pragma once

#include <cstdint>
#include <vector>

namespace igev::training {

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  // A generator for (seed, a, b, ...) that does not depend on how many numbers others drew.
  static Rng For(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0);

  uint64_t Next();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi) (numpy.random.randint semantics: hi exclusive); lo < hi.
  int64_t Int(int64_t lo, int64_t hi);
  bool Bernoulli(double p) { return Uniform() < p; }
  // k distinct indices of 0..n-1 in random order (random.sample(range(n), k)); k <= n.
  std::vector<int> Sample(int n, int k);
  // A random permutation of 0..n-1.
  std::vector<int64_t> Permutation(int64_t n);

 private:
  uint64_t state_;
};

}  // namespace igev::training
