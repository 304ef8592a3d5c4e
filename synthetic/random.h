// Deterministic random numbers for the synthetic data generator.
//
// std::mt19937_64's output sequence is fixed by the C++ standard, but std::uniform_real_distribution,
// std::normal_distribution and friends are implementation-defined (libstdc++ and libc++ give other
// numbers, and libstdc++ changed uniform_real_distribution once). So every distribution here is
// written out explicitly on top of the raw 64-bit engine output: the same seed gives the same scene on
// every standard library. (Rendered bytes can still differ across Embree, OpenCV or libjpeg versions
// and compilers' floating-point contraction; the tests check identity within one build.)
#pragma once

#include <cstdint>
#include <random>

namespace igev::synthetic {

// SplitMix64 finaliser: decorrelates nearby seeds (seed, seed + 1, ...) before they enter the engine.
uint64_t MixSeed(uint64_t value);

class Rng {
 public:
  explicit Rng(uint64_t seed) : seed_(seed), engine_(MixSeed(seed)) {}

  // Raw 64-bit engine output.
  uint64_t Next() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi] (inclusive), unbiased (rejection sampling).
  int UniformInt(int lo, int hi);
  // Standard normal via Box-Muller (one value per call; the second value is discarded so that the
  // sequence does not depend on call history).
  double Normal();
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }
  bool Bernoulli(double p) { return Uniform() < p; }
  // log-uniform in [lo, hi) (lo > 0): scales drawn evenly per octave.
  double LogUniform(double lo, double hi);
  // An independent generator for a sub-task (a scene, a view, a texture), derived from this one's seed
  // and `stream_id` without consuming numbers from this generator, so adding a sub-task never shifts
  // the numbers another one sees.
  Rng Fork(uint64_t stream_id) const;
  uint64_t seed() const { return seed_; }

 private:
  uint64_t seed_;
  std::mt19937_64 engine_;
};

}  // namespace igev::synthetic
