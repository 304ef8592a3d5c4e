// The reader entry points exercised by the libFuzzer targets (tests/fuzz/fuzz_main.cc, clang) and
// replayed on the kept inputs by the regression test (tests/fuzz_regression_test.cc, any compiler).
//
// Contract of every target: feed the bytes to one reader through its std::istream (or in-memory)
// overload. Returning normally (the input parsed) or throwing igev::DataError (the input was
// rejected with a message naming the source) is expected. Anything else is a bug: a plain
// igev::Error means a THROW_CHECK meant for callers fired on file data, any other exception, a
// sanitizer report, an out-of-memory or a hang is a reader defect. Where a reader accepts an
// input, the target also checks what the reader promises about its result (views inside their
// storage, counts consistent, write-then-read round trips) and aborts through FUZZ_CHECK if not.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace igev::fuzz {

using FuzzFunction = void (*)(const uint8_t* data, size_t size);

struct FuzzTarget {
  const char* name;  // also the folder name under tests/fuzz/corpus and tests/fuzz/regressions
  FuzzFunction run;
};

// Every target, in a fixed order.
const std::vector<FuzzTarget>& AllTargets();
// The target of this name, or nullptr.
const FuzzTarget* FindTarget(const std::string& name);

// Runs one input: returns true if it parsed, false if it was rejected with igev::DataError.
// Any other exception propagates (the caller decides: libFuzzer crashes, the gtest fails).
bool RunInput(const FuzzTarget& target, const uint8_t* data, size_t size);

// Quietens the project logger (readers warn on odd input; at fuzzing speed that is noise).
void QuietLogging();

}  // namespace igev::fuzz
