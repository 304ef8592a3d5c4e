// Deterministic random numbers for the synthetic data generator: io/base/random.h's distributions
// over std::mt19937_64, with forks for sub-tasks. The same seed gives the same scene on every
// standard library. (Rendered bytes can still differ across Embree, OpenCV or libjpeg versions and
// compilers' floating-point contraction; the tests check identity within one build.)
#pragma once

#include <cstdint>
#include <random>

#include "io/base/random.h"

namespace igev::synthetic {

// SplitMix64 finaliser: decorrelates nearby seeds (seed, seed + 1, ...) before they enter the engine.
inline uint64_t MixSeed(uint64_t value) { return SplitMix64Mix(value + 0x9E3779B97F4A7C15ULL); }

class Rng : public RandomGenerator<std::mt19937_64> {
 public:
  explicit Rng(uint64_t seed) : RandomGenerator(std::mt19937_64(MixSeed(seed))), seed_(seed) {}

  // An independent generator for a sub-task (a scene, a view, a texture), derived from this one's seed
  // and `stream_id` without consuming numbers from this generator, so adding a sub-task never shifts
  // the numbers another one sees.
  Rng Fork(uint64_t stream_id) const { return Rng(MixSeed(seed_ ^ MixSeed(stream_id * 0xD1B54A32D192ED03ULL + 1))); }
  uint64_t seed() const { return seed_; }

 private:
  uint64_t seed_;
};

}  // namespace igev::synthetic
