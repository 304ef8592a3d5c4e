// Replays the inputs the fuzzers found (tests/fuzz/regressions/<target>/) and the seed corpora
// (tests/fuzz/corpus/<target>/) through the same reader entry points as the libFuzzer targets
// (tests/fuzz/fuzz_targets.cc), in the normal build: each input must parse or be rejected with
// igev::DataError; a crash, a sanitizer report (in the ASan build), a broken reader promise
// (FUZZ_CHECK aborts) or any other exception fails the test.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "io/base/file_util.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/testing.h"

namespace igev::fuzz {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> FilesIn(const std::string& dir) {
  std::vector<std::string> files;
  if (!fs::is_directory(dir)) return files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file()) files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string FuzzDir() { return JoinPath(testing::SourceDir(), "tests/fuzz"); }

struct Replay {
  int parsed = 0;
  int rejected = 0;
};

Replay ReplayDir(const FuzzTarget& target, const std::string& dir) {
  Replay replay;
  for (const std::string& file : FilesIn(dir)) {
    SCOPED_TRACE(file);
    const std::vector<uint8_t> bytes = ReadFileBytes(file);
    try {
      if (RunInput(target, bytes.data(), bytes.size())) {
        ++replay.parsed;
      } else {
        ++replay.rejected;
      }
    } catch (const std::exception& e) {
      ADD_FAILURE() << target.name << ": " << file << " threw something other than igev::DataError: " << e.what();
    }
  }
  return replay;
}

class FuzzRegressionTest : public ::testing::TestWithParam<FuzzTarget> {
 protected:
  void SetUp() override { QuietLogging(); }
};

TEST_P(FuzzRegressionTest, KeptInputsParseOrAreRejected) {
  const FuzzTarget& target = GetParam();
  const Replay kept = ReplayDir(target, JoinPath(FuzzDir(), std::string("regressions/") + target.name));
  RecordProperty("regressions_parsed", kept.parsed);
  RecordProperty("regressions_rejected", kept.rejected);
}

// The seeds are real or writer-produced files: every one must parse, or the seed is useless (and a
// reader regression would go unnoticed). A seed that is deliberately invalid has "bad" in its name.
TEST_P(FuzzRegressionTest, SeedsParse) {
  const FuzzTarget& target = GetParam();
  const std::string dir = JoinPath(FuzzDir(), std::string("corpus/") + target.name);
  const std::vector<std::string> files = FilesIn(dir);
  ASSERT_FALSE(files.empty()) << "no seed corpus in " << dir;
  for (const std::string& file : files) {
    SCOPED_TRACE(file);
    const std::vector<uint8_t> bytes = ReadFileBytes(file);
    const bool expect_parse = fs::path(file).filename().string().find("bad") == std::string::npos;
    bool parsed = false;
    try {
      parsed = RunInput(target, bytes.data(), bytes.size());
    } catch (const std::exception& e) {
      ADD_FAILURE() << "threw something other than igev::DataError: " << e.what();
      continue;
    }
    EXPECT_EQ(parsed, expect_parse) << target.name << " seed " << file;
  }
}

INSTANTIATE_TEST_SUITE_P(AllReaders, FuzzRegressionTest, ::testing::ValuesIn(AllTargets()),
                         [](const ::testing::TestParamInfo<FuzzTarget>& info) { return std::string(info.param.name); });

TEST(FuzzRegression, EveryFolderNamesATarget) {
  std::set<std::string> names;
  for (const FuzzTarget& target : AllTargets()) names.insert(target.name);
  EXPECT_EQ(names.size(), AllTargets().size());
  for (const char* kind : {"corpus", "regressions"}) {
    const std::string dir = JoinPath(FuzzDir(), kind);
    if (!fs::is_directory(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_directory()) {
        EXPECT_TRUE(names.count(entry.path().filename().string())) << "unknown target folder " << entry.path();
      }
    }
  }
  EXPECT_TRUE(fs::is_directory(JoinPath(FuzzDir(), "corpus"))) << "run from the source tree (CTest does)";
}

}  // namespace
}  // namespace igev::fuzz
