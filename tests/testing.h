// Test helpers shared by every test binary (no LibTorch here).
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

namespace igev::testing {

// The read-only shared folder (paper, docs, fixtures, data): $IGEV_SHARED_DIR if set, else
// <source dir>/../shared. Returns "" if it does not exist.
std::string SharedDir();

// SharedDir() + "/" + relative, or "" if the shared folder or that path is missing.
std::string SharedPath(const std::string& relative);

// The project's source directory ($IGEV_SOURCE_DIR, set by CTest, else the working directory).
std::string SourceDir();

// A fresh, empty directory under the system temp dir, unique per call; removed at process exit
// unless IGEV_KEEP_TEST_DIRS is set.
std::string CreateTestDir(const std::string& name);

// True when the shared folder must be present (IGEV_REQUIRE_SHARED=1, set by .ci/run): a missing
// fixture then fails the test instead of skipping it.
bool SharedRequired();

// Expects `f` to throw igev::DataError whose message contains `needle` (a file name, a problem).
void ExpectDataError(const std::function<void()>& f, const std::string& needle);
// ... whose message contains every string of `parts`.
void ExpectDataErrorMentioning(const std::function<void()>& f, const std::vector<std::string>& parts);
// ... whose message starts with `source` (the file or stream it names) and contains `needle`.
void ExpectDataErrorFrom(const std::function<void()>& f, const std::string& source, const std::string& needle);

}  // namespace igev::testing

// Skips the test (or fails it when IGEV_REQUIRE_SHARED=1) if ../shared/<relative> is missing;
// otherwise defines `const std::string var` holding its absolute path.
#define IGEV_SHARED_OR_SKIP(var, relative)                                                         \
  const std::string var = ::igev::testing::SharedPath(relative);                                  \
  if (var.empty()) {                                                                               \
    if (::igev::testing::SharedRequired()) {                                                       \
      FAIL() << "required shared data missing: " << (relative)                                     \
             << " (set IGEV_SHARED_DIR to the shared folder)";                                     \
    }                                                                                              \
    GTEST_SKIP() << "shared data not found: " << (relative)                                        \
                 << " (expected ../shared beside the checkout or IGEV_SHARED_DIR)";                \
  }
