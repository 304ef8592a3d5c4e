// libFuzzer entry point of one target; IGEV_FUZZ_TARGET names it (see tests/fuzz/CMakeLists.txt).
// igev::DataError is the expected rejection; any other exception escapes and aborts (a crash).
#include <cstdio>
#include <cstdlib>

#include "tests/fuzz/fuzz_targets.h"

#ifndef IGEV_FUZZ_TARGET
#error "define IGEV_FUZZ_TARGET to the target name"
#endif

namespace {
const igev::fuzz::FuzzTarget* target = nullptr;
}

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  igev::fuzz::QuietLogging();
  target = igev::fuzz::FindTarget(IGEV_FUZZ_TARGET);
  if (target == nullptr) {
    std::fprintf(stderr, "unknown fuzz target %s\n", IGEV_FUZZ_TARGET);
    std::abort();
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  igev::fuzz::RunInput(*target, data, size);
  return 0;
}
