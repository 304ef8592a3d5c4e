// Deterministic random numbers, the same on every standard library. std::mt19937_64's output is fixed
// by the C++ standard, but std::uniform_real_distribution, std::normal_distribution and friends are
// implementation-defined (libstdc++ and libc++ give other numbers, and libstdc++ changed
// uniform_real_distribution once), so every distribution here is written out on top of a raw 64-bit
// engine. Two engines use it: the synthetic renderer's (synthetic/random.h: std::mt19937_64, forked
// per scene, view and texture) and training's (training/random.h: SplitMix64, one stateless
// generator per step and sample, so that a resumed run draws what the uninterrupted run would have).
#pragma once

#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include "io/base/check.h"

namespace igev {

// SplitMix64's output function: decorrelates nearby values (seed, seed + 1, ...).
inline uint64_t SplitMix64Mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// The SplitMix64 engine: a counter stepped by the golden ratio, mixed.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t state) : state_(state) {}
  uint64_t operator()() {
    state_ += 0x9E3779B97F4A7C15ULL;
    return SplitMix64Mix(state_);
  }

 private:
  uint64_t state_;
};

// The distributions, over `Engine` (any callable returning uniform 64-bit values).
template <class Engine>
class RandomGenerator {
 public:
  explicit RandomGenerator(Engine engine) : engine_(std::move(engine)) {}

  // Raw 64-bit engine output.
  uint64_t Next() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  bool Bernoulli(double p) { return Uniform() < p; }
  // Uniform integer in [lo, hi], both ends included (std::uniform_int_distribution's convention).
  int UniformInt(int lo, int hi) {
    THROW_CHECK_LE(lo, hi);
    return static_cast<int>(static_cast<int64_t>(lo) +
                            static_cast<int64_t>(Below(static_cast<uint64_t>(static_cast<int64_t>(hi) - lo) + 1)));
  }
  // Uniform integer in [lo, hi), hi excluded (numpy.random.randint's, as the authors' training code).
  int64_t Int(int64_t lo, int64_t hi) {
    THROW_CHECK_LT(lo, hi) << "Rng::Int needs lo < hi";
    return lo + static_cast<int64_t>(Below(static_cast<uint64_t>(hi - lo)));
  }
  // Standard normal via Box-Muller (one value per call; the second value is discarded so that the
  // sequence does not depend on call history).
  double Normal() {
    // 1 - Uniform() lies in (0, 1], so the log is finite.
    const double u1 = 1.0 - Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }
  // Log-uniform in [lo, hi) (lo > 0): scales drawn evenly per octave.
  double LogUniform(double lo, double hi) {
    THROW_CHECK_GT(lo, 0.0);
    return lo * std::exp(std::log(hi / lo) * Uniform());
  }
  // k distinct indices of 0..n-1 in random order (random.sample(range(n), k)); k <= n.
  std::vector<int> Sample(int n, int k) {
    THROW_CHECK(k >= 0 && k <= n) << "cannot sample " << k << " of " << n;
    std::vector<int> pool(n);
    std::iota(pool.begin(), pool.end(), 0);
    for (int i = 0; i < k; ++i) std::swap(pool[i], pool[Int(i, n)]);
    pool.resize(k);
    return pool;
  }
  // A random permutation of 0..n-1 (Fisher-Yates from the end).
  std::vector<int64_t> Permutation(int64_t n) {
    std::vector<int64_t> p(n);
    std::iota(p.begin(), p.end(), 0);
    for (int64_t i = n - 1; i > 0; --i) std::swap(p[i], p[Int(0, i + 1)]);
    return p;
  }

 private:
  // Uniform in [0, range), unbiased: engine outputs at or above the largest multiple of range that
  // fits in 64 bits are drawn again.
  uint64_t Below(uint64_t range) {
    const uint64_t limit = UINT64_MAX - UINT64_MAX % range;
    uint64_t x = engine_();
    while (x >= limit) x = engine_();
    return x % range;
  }

  Engine engine_;
};

}  // namespace igev
