// RunColmapSparse with several matching + mapping attempts, on the real colmap binary, and the rule
// that picks among the attempts' models.
#include "mvs/pipeline/colmap_runner.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <nlohmann/json.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/colmap_model.h"
#include "mvs/pipeline/demo_images_testing.h"
#include "tests/testing.h"

namespace igev::mvs {
namespace {
namespace fs = std::filesystem;

SparseModelSummary Candidate(const std::string& path, size_t images, size_t points, double error) {
  SparseModelSummary s;
  s.path = path;
  s.registered_images = images;
  s.points = points;
  s.mean_reprojection_error = error;
  return s;
}

TEST(ChooseSparseModel, MostImagesThenMostPointsThenLowestError) {
  EXPECT_EQ(ChooseSparseModel({}), -1);
  EXPECT_EQ(ChooseSparseModel({Candidate("a", 0, 0, 0)}), -1);
  // More registered images win over more points.
  EXPECT_EQ(ChooseSparseModel({Candidate("a", 15, 3000, 0.3), Candidate("b", 16, 1500, 0.5)}), 1);
  // Equal images: more points win (a misplaced-camera run triangulates fewer).
  EXPECT_EQ(ChooseSparseModel({Candidate("a", 16, 1796, 0.50), Candidate("b", 16, 2100, 0.37),
                               Candidate("c", 16, 1904, 0.42)}),
            1);
  // Equal images and points: the lower reprojection error wins; a full tie keeps the first.
  EXPECT_EQ(ChooseSparseModel({Candidate("a", 16, 2000, 0.40), Candidate("b", 16, 2000, 0.38)}), 1);
  EXPECT_EQ(ChooseSparseModel({Candidate("a", 16, 2000, 0.38), Candidate("b", 16, 2000, 0.38)}), 0);
}

TEST(SummarizeSparseModel, UnreadableFolderRegistersNothing) {
  const std::string dir = igev::testing::CreateTestDir("colmap_summary_missing");
  const SparseModelSummary s = SummarizeSparseModel(JoinPath(dir, "0"), 2);
  EXPECT_EQ(s.registered_images, 0u);
  EXPECT_EQ(s.attempt, 2);
}

// The demo scene (16 views, 320x240) through feature extraction, two matching + mapping attempts and
// undistortion; then resumption, a one-attempt run on the same features, and the error for asking
// several attempts of a database a one-attempt run has matched.
TEST(ColmapOptions, AutoChoosesTheLargeSceneStepsFromTheThreshold) {
  ColmapOptions options;
  options.large_scene_images = 200;
  EXPECT_EQ(ResolveMatcher(options, 199), "exhaustive");
  EXPECT_EQ(ResolveMatcher(options, 200), "vocab_tree");
  EXPECT_EQ(ResolveMapper(options, 199), "incremental");
  EXPECT_EQ(ResolveMapper(options, 200), "hierarchical");
  options.matcher = "sequential";
  options.mapper = "incremental";
  EXPECT_EQ(ResolveMatcher(options, 5000), "sequential");
  EXPECT_EQ(ResolveMapper(options, 5000), "incremental");
  options.matcher = "brute";
  EXPECT_FALSE(options.Check());
}

// The large-scene steps on the demo scene (the threshold lowered to its 16 views): a vocabulary
// tree built from its own features, the vocab-tree matcher and the hierarchical mapper in clusters
// of at most 10 images, merged into one model that registers most views.
TEST(RunColmapSparse, LargeSceneStepsBuildOneModel) {
  if (!ColmapAvailable()) GTEST_SKIP() << "the colmap binary is not installed (Debian package colmap)";
  const std::string dir = igev::testing::CreateTestDir("colmap_large");
  const std::string images = RenderDemoImages(dir);
  EXPECT_EQ(CountImageFiles(images), 16);
  const std::string ws = JoinPath(dir, "ws");
  ColmapOptions options;
  options.num_threads = 2;
  options.sift_max_num_features = 2048;
  options.large_scene_images = 10;
  options.hierarchical_leaf_images = 10;
  ASSERT_EQ(RunColmapSparse(images, ws, options), JoinPath(ws, "sparse"));
  EXPECT_TRUE(FileExists(JoinPath(ws, "sparse_distorted/vocab_tree.bin")));
  for (const char* step : {"vocab_tree_builder", "vocab_tree_matcher", "hierarchical_mapper"}) {
    EXPECT_TRUE(FileExists(JoinPath(ws, std::string("logs/colmap_") + step + ".done"))) << step;
  }
  EXPECT_FALSE(FileExists(JoinPath(ws, "logs/colmap_exhaustive_matcher.done")));
  const io::SparseModel undistorted = io::ReadSparseModel(JoinPath(ws, "sparse"));
  EXPECT_GE(undistorted.images.size(), 12u) << "the merged hierarchical model registered too few of the 16 views";
  EXPECT_GT(undistorted.points3D.size(), 500u);
}

TEST(RunColmapSparse, AttemptsAreKeptApartAndTheBestIsUndistorted) {
  if (!ColmapAvailable()) GTEST_SKIP() << "the colmap binary is not installed (Debian package colmap)";
  const std::string dir = igev::testing::CreateTestDir("colmap_attempts");
  const std::string images = RenderDemoImages(dir);
  const std::string ws = JoinPath(dir, "ws");

  ColmapOptions options;
  options.num_threads = 2;
  options.sift_max_num_features = 2048;  // matching time grows with the feature count
  options.sfm_attempts = 2;
  ASSERT_EQ(RunColmapSparse(images, ws, options), JoinPath(ws, "sparse"));

  const std::string distorted = JoinPath(ws, "sparse_distorted");
  for (const char* attempt : {"attempt_1", "attempt_2"}) {
    EXPECT_TRUE(FileExists(JoinPath(JoinPath(distorted, attempt), "database.db"))) << attempt;
    EXPECT_TRUE(DirExists(JoinPath(JoinPath(distorted, attempt), "0"))) << attempt;
  }
  const nlohmann::json choice = nlohmann::json::parse(ReadFileText(JoinPath(ws, "logs/colmap_models.json")));
  std::vector<SparseModelSummary> candidates;
  std::set<int> attempts_seen;
  for (const auto& c : choice.at("candidates")) {
    candidates.push_back(SummarizeSparseModel(c.at("path").get<std::string>(), c.at("attempt").get<int>()));
    EXPECT_EQ(candidates.back().points, c.at("points").get<size_t>());
    attempts_seen.insert(c.at("attempt").get<int>());
  }
  EXPECT_EQ(attempts_seen, (std::set<int>{1, 2}));
  const int chosen = ChooseSparseModel(candidates);
  ASSERT_GE(chosen, 0);
  EXPECT_EQ(choice.at("chosen").get<std::string>(), candidates[chosen].path);
  const io::SparseModel undistorted = io::ReadSparseModel(JoinPath(ws, "sparse"));
  EXPECT_EQ(undistorted.images.size(), candidates[chosen].registered_images);
  EXPECT_GE(undistorted.images.size(), 14u) << "COLMAP registered too few of the 16 demo views";
  EXPECT_EQ(undistorted.points3D.size(), candidates[chosen].points);
  for (const auto& [id, camera] : undistorted.cameras) EXPECT_TRUE(camera.IsPinhole());

  // A rerun resumes: no step runs again, so no log is rewritten.
  const auto log_time = fs::last_write_time(JoinPath(ws, "logs/colmap_mapper_attempt_2.log"));
  RunColmapSparse(images, ws, options);
  EXPECT_EQ(fs::last_write_time(JoinPath(ws, "logs/colmap_mapper_attempt_2.log")), log_time);

  // One attempt on the same features matches the workspace's own database (the usual layout) ...
  options.sfm_attempts = 1;
  RunColmapSparse(images, ws, options);
  EXPECT_TRUE(DirExists(JoinPath(distorted, "0")));
  EXPECT_EQ(nlohmann::json::parse(ReadFileText(JoinPath(ws, "logs/colmap_models.json"))).at("chosen"),
            JoinPath(distorted, "0"));
  // ... after which several attempts would start from matched features: a clear error.
  options.sfm_attempts = 2;
  try {
    RunColmapSparse(images, ws, options);
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("database.db"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--overwrite"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace igev::mvs
