// Deterministic random numbers for training: every random choice of a step (which samples, which
// source views, the depth scale, colour jitter, crops) is drawn from a generator derived from
// (seed, step, sample slot) alone, so a run resumed at step N draws exactly what the uninterrupted
// run would have drawn, with no generator state to save. The distributions are io/base/random.h's
// over SplitMix64.
#pragma once

#include <cstdint>

#include "io/base/random.h"

namespace igev::training {

class Rng : public RandomGenerator<SplitMix64> {
 public:
  explicit Rng(uint64_t seed) : RandomGenerator(SplitMix64(seed)) {}
  // A generator for (seed, a, b, ...) that does not depend on how many numbers others drew.
  static Rng For(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0);
};

}  // namespace igev::training
