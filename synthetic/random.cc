#include "synthetic/random.h"

#include <cmath>

#include "io/base/check.h"

namespace igev::synthetic {

uint64_t MixSeed(uint64_t value) {
  value += 0x9E3779B97F4A7C15ULL;
  value = (value ^ (value >> 30)) * 0xBF58476D1CE4E5B9ULL;
  value = (value ^ (value >> 27)) * 0x94D049BB133111EBULL;
  return value ^ (value >> 31);
}

int Rng::UniformInt(int lo, int hi) {
  THROW_CHECK_LE(lo, hi);
  const uint64_t range = static_cast<uint64_t>(static_cast<int64_t>(hi) - lo) + 1;
  // Largest multiple of range that fits in 2^64, so every residue is equally likely.
  const uint64_t limit = (~uint64_t{0} / range) * range;
  uint64_t value;
  do {
    value = engine_();
  } while (value >= limit);
  return static_cast<int>(static_cast<int64_t>(lo) + static_cast<int64_t>(value % range));
}

double Rng::Normal() {
  // 1 - Uniform() lies in (0, 1], so the log is finite.
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

double Rng::LogUniform(double lo, double hi) {
  THROW_CHECK_GT(lo, 0.0);
  return lo * std::exp(std::log(hi / lo) * Uniform());
}

Rng Rng::Fork(uint64_t stream_id) const {
  return Rng(MixSeed(seed_ ^ MixSeed(stream_id * 0xD1B54A32D192ED03ULL + 1)));
}

}  // namespace igev::synthetic
