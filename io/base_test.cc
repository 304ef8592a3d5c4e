// Tests of io/base (checks, atomic files, progress formatting); registered by io/io.cmake.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>
#include <vector>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/parallel.h"
#include "io/base/progress.h"
#include "io/base/random.h"
#include "tests/testing.h"

namespace igev {
namespace {

size_t CountEntries(const std::string& dir) {
  size_t n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    (void)entry;
    ++n;
  }
  return n;
}

TEST(Check, ErrorsCarryContext) {
  try {
    THROW_CHECK_EQ(1 + 1, 3) << "extra context";
    ADD_FAILURE();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("base_test.cc"), std::string::npos) << what;
    EXPECT_NE(what.find("extra context"), std::string::npos) << what;
    EXPECT_NE(what.find("(2 vs. 3)"), std::string::npos) << what;
  }
  try {
    THROW_DATA_ERROR("scan1/cams/00000000_cam.txt") << "truncated";
    ADD_FAILURE();
  } catch (const DataError& e) {
    EXPECT_EQ(std::string(e.what()), "scan1/cams/00000000_cam.txt: truncated");
    EXPECT_EQ(e.source(), "scan1/cams/00000000_cam.txt");
  }
  EXPECT_NO_THROW(THROW_CHECK(true) << "never evaluated");
}

TEST(FileUtil, AtomicWriteCommitsOnSuccess) {
  const std::string dir = testing::CreateTestDir("atomic_ok");
  const std::string path = JoinPath(dir, "out.txt");
  WriteFileAtomically(path, [](std::ostream& out) { out << "hello"; });
  EXPECT_EQ(ReadFileText(path), "hello");
  // Overwrite replaces the content as a whole.
  WriteFileAtomically(path, [](std::ostream& out) { out << "second"; });
  EXPECT_EQ(ReadFileText(path), "second");
  EXPECT_EQ(CountEntries(dir), 1u);
}

TEST(FileUtil, AtomicWriteLeavesNoTemporaryOnException) {
  const std::string dir = testing::CreateTestDir("atomic_throw");
  const std::string path = JoinPath(dir, "out.bin");
  WriteFileAtomically(path, [](std::ostream& out) { out << "old"; });
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& out) {
                                     out << "partial data";
                                     throw std::runtime_error("writer failed");
                                   }),
               std::runtime_error);
  EXPECT_EQ(ReadFileText(path), "old");  // the previous file is untouched
  EXPECT_EQ(CountEntries(dir), 1u);      // and no temporary remains

  const std::string via = JoinPath(dir, "image.png");
  EXPECT_THROW(WriteFileAtomicallyVia(via,
                                      [](const std::string& tmp) {
                                        EXPECT_EQ(LowerExtension(tmp), ".png");  // extension kept for writers
                                        std::ofstream(tmp) << "half";
                                        throw std::runtime_error("encoder failed");
                                      }),
               std::runtime_error);
  EXPECT_FALSE(FileExists(via));
  EXPECT_EQ(CountEntries(dir), 1u);
  // A writer that never creates its file is an error, not a silent success.
  EXPECT_THROW(WriteFileAtomicallyVia(via, [](const std::string&) {}), DataError);
  EXPECT_EQ(CountEntries(dir), 1u);
}

TEST(FileUtil, ReadErrorsNameTheFile) {
  const std::string dir = testing::CreateTestDir("read_errors");
  try {
    ReadFileBytes(JoinPath(dir, "missing.bin"));
    ADD_FAILURE();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.bin"), std::string::npos);
  }
  EXPECT_THROW(OpenInputFile(dir), DataError);  // a directory
  const std::string nested = JoinPath(JoinPath(dir, "a"), "b");
  CreateDirs(nested);
  CreateDirs(nested);  // idempotent
  EXPECT_TRUE(DirExists(nested));
  EXPECT_EQ(LowerExtension("x/y/Depth.PFM"), ".pfm");
  EXPECT_EQ(LowerExtension("noext"), "");
}

TEST(Progress, FormatDuration) {
  EXPECT_EQ(FormatDuration(4.16), "4.2s");
  EXPECT_EQ(FormatDuration(0), "0.0s");
  EXPECT_EQ(FormatDuration(185), "3m05s");
  EXPECT_EQ(FormatDuration(3600 + 2 * 60 + 30), "1h02m");
  EXPECT_EQ(FormatDuration(-1), "?");
  EXPECT_EQ(FormatDuration(std::numeric_limits<double>::infinity()), "?");
}

TEST(Progress, ReporterCountsSteps) {
  ProgressReporter progress("depth", 3);
  progress.Step("a");
  progress.Skip("b", "exists");
  progress.Step();
  EXPECT_EQ(progress.done(), 3);
}

TEST(Timer, MeasuresASleepAndRestarts) {
  Timer timer;
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  const double slept = timer.ElapsedSeconds();
  EXPECT_GE(slept, 0.029);  // a steady clock never runs short of a sleep
  timer.Restart();
  EXPECT_LT(timer.ElapsedSeconds(), slept);
}

}  // namespace

// The two integer conventions draw the same numbers: [lo, hi] inclusive is [lo, hi + 1) exclusive.
TEST(Random, IntegerConventionsAgree) {
  RandomGenerator<SplitMix64> inclusive(SplitMix64(42)), exclusive(SplitMix64(42));
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 7000; ++i) {
    const int a = inclusive.UniformInt(-3, 3);
    ASSERT_EQ(a, exclusive.Int(-3, 4));
    ASSERT_GE(a, -3);
    ASSERT_LE(a, 3);
    ++counts[a + 3];
  }
  for (int c : counts) EXPECT_NEAR(c, 1000, 150);  // ~5 sigma of a binomial(7000, 1/7)
  EXPECT_THROW(inclusive.UniformInt(2, 1), Error);
  EXPECT_THROW(exclusive.Int(2, 2), Error);
}

TEST(Random, PermutationAndSample) {
  RandomGenerator<SplitMix64> rng(SplitMix64(3));
  std::vector<int64_t> p = rng.Permutation(50);
  std::vector<int64_t> sorted = p;
  std::sort(sorted.begin(), sorted.end());
  for (int64_t i = 0; i < 50; ++i) EXPECT_EQ(sorted[i], i);
  EXPECT_NE(p, sorted);  // a given seed; the identity has probability 1/50!
  const std::vector<int> s = rng.Sample(10, 4);
  ASSERT_EQ(s.size(), 4u);
  for (int v : s) EXPECT_TRUE(v >= 0 && v < 10);
  EXPECT_EQ(std::set<int>(s.begin(), s.end()).size(), 4u);
}

TEST(Random, UniformAndNormalMoments) {
  RandomGenerator<SplitMix64> rng(SplitMix64(9));
  double sum = 0, sum2 = 0, normal_sum = 0, normal_sum2 = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform(2.0, 4.0);
    ASSERT_GE(u, 2.0);
    ASSERT_LT(u, 4.0);
    sum += u;
    sum2 += u * u;
    const double z = rng.Normal();
    normal_sum += z;
    normal_sum2 += z * z;
  }
  EXPECT_NEAR(sum / n, 3.0, 0.03);
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0 / 3.0, 0.02);
  EXPECT_NEAR(normal_sum / n, 0.0, 0.04);
  EXPECT_NEAR(normal_sum2 / n, 1.0, 0.05);
}

TEST(Parallel, ChunksCoverEveryIndexOnceAndRethrow) {
  std::vector<int> hits(100003, 0);
  ParallelForChunks(hits.size(), 3, 1000, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) ++hits[i];
  });
  for (int h : hits) ASSERT_EQ(h, 1);
  EXPECT_THROW(ParallelForChunks(100, 2, 1, [](size_t b, size_t) { THROW_CHECK(b != 50); }), Error);
}

}  // namespace igev
