#include "training/random.h"

namespace igev::training {

Rng Rng::For(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  uint64_t h = SplitMix64Mix(seed + 0x9e3779b97f4a7c15ULL);
  h = SplitMix64Mix(h ^ (a + 0x632be59bd9b4e019ULL));
  h = SplitMix64Mix(h ^ (b + 0x85ebca6b27d4eb4fULL));
  h = SplitMix64Mix(h ^ (c + 0xc2b2ae3d27d4eb4fULL));
  return Rng(h);
}

}  // namespace igev::training
