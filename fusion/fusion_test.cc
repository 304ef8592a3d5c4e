#include "fusion/fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"
#include "tests/testing.h"

namespace igev::fusion {
namespace {

// A fronto-parallel plane z = kZ (world) seen by cameras with R = I at centres (cx, cy, 0) in
// baseline units: a unit of baseline shifts the image by kF / kZ = 3 pixels exactly, so sampling the
// constant source depth is exact wherever the source pixel is inside the image.
constexpr int kW = 64, kH = 48;
constexpr double kF = 60, kZ = 20;

struct SyntheticView {
  double cx = 0, cy = 0;     // camera centre (world x, y; z = 0)
  double depth_scale = 1.0;  // != 1: a wrong (outlier) depth map
  std::vector<int> sources;
};

std::string Id(int id) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%08d", id);
  return buf;
}

// Writes a DTU-layout scan: <dir>/scan/{cams,images,pair.txt} and <dir>/depth/%08d.pfm.
void WriteScene(const std::string& dir, const std::vector<SyntheticView>& views, double noise = 0, int seed = 1) {
  CreateDirs(dir + "/scan/cams");
  CreateDirs(dir + "/scan/images");
  CreateDirs(dir + "/depth");
  std::mt19937 rng(seed);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  std::vector<io::ViewPair> pairs;
  for (int v = 0; v < static_cast<int>(views.size()); ++v) {
    io::MvsnetCamera cam;
    cam.intrinsic << kF, 0, kW / 2.0, 0, kF, kH / 2.0, 0, 0, 1;
    cam.extrinsic.setIdentity();
    cam.extrinsic(0, 3) = -views[v].cx;
    cam.extrinsic(1, 3) = -views[v].cy;
    cam.depth_tokens = {10, 30};
    io::WriteMvsnetCamera(dir + "/scan/cams/" + Id(v) + "_cam.txt", cam);
    cv::Mat rgb(kH, kW, CV_8UC3);
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(4 * x, 5 * y, 40 * v + 7);
    }
    io::WriteImageRgb(dir + "/scan/images/" + Id(v) + ".png", rgb);
    cv::Mat depth(kH, kW, CV_32FC1);
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) {
        depth.at<float>(y, x) = static_cast<float>(kZ * views[v].depth_scale) * (1.0f + static_cast<float>(noise) * gauss(rng));
      }
    }
    io::WritePfm(dir + "/depth/" + Id(v) + ".pfm", depth);
    io::ViewPair pair;
    pair.ref_id = v;
    for (int s : views[v].sources) pair.sources.emplace_back(s, 1.0);
    pairs.push_back(pair);
  }
  io::WritePairFile(dir + "/scan/pair.txt", pairs);
}

FusionInput LoadScene(const std::string& dir) {
  DtuLayoutOptions layout;
  layout.scan_dir = dir + "/scan";
  layout.depth_dir = dir + "/depth";
  return BuildFusionInputFromDtu(layout);
}

// Known answer for the noise-free plane: a pixel of view v is consistent with source s exactly when
// its shifted position lies inside the image; it is kept when at least 2 sources are consistent.
int64_t ExpectedKept(const std::vector<SyntheticView>& views, int v, const std::vector<int>& sources) {
  int64_t kept = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      int count = 0;
      for (int s : sources) {
        const double xs = x - kF / kZ * (views[s].cx - views[v].cx);
        const double ys = y - kF / kZ * (views[s].cy - views[v].cy);
        if (xs >= 0 && xs <= kW - 1 && ys >= 0 && ys <= kH - 1) ++count;
      }
      if (count >= 2 && sources.size() >= 2) ++kept;
    }
  }
  return kept;
}

std::vector<SyntheticView> CrossScene() {
  // Centre view plus four neighbours one baseline unit away (3-pixel shifts); everyone sees everyone.
  std::vector<SyntheticView> views(5);
  const double centres[5][2] = {{0, 0}, {1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  for (int v = 0; v < 5; ++v) {
    views[v].cx = centres[v][0];
    views[v].cy = centres[v][1];
    for (int s = 0; s < 5; ++s) {
      if (s != v) views[v].sources.push_back(s);
    }
  }
  return views;
}

// Gives view 0 a confidence map (written to <dir>/conf): `left` on its left half, `right` on the rest.
FusionInput WithHalfConfidence(const std::string& dir, FusionInput input, float left, float right) {
  CreateDirs(dir + "/conf");
  cv::Mat conf(kH, kW, CV_32FC1, cv::Scalar(right));
  conf.colRange(0, kW / 2).setTo(left);
  io::WritePfm(dir + "/conf/" + Id(0) + ".pfm", conf);
  input.views[0].confidence_path = dir + "/conf/" + Id(0) + ".pfm";
  return input;
}

FusionOptions Quiet(FusionOptions options = FusionOptions()) {
  options.num_threads = 2;
  return options;
}

TEST(Fusion, ConstantDepthPlaneKeepsEveryConsistentPixelOnThePlane) {
  const std::string dir = testing::CreateTestDir("fusion_plane");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views);
  const FusionResult result = FuseDepthMaps(LoadScene(dir), Quiet());
  int64_t expected_total = 0;
  for (int v = 0; v < 5; ++v) {
    const int64_t expected = ExpectedKept(views, v, views[v].sources);
    EXPECT_EQ(result.summary.views[v].kept, expected) << "view " << v;
    EXPECT_GT(expected, kW * kH * 8 / 10);
    expected_total += expected;
  }
  EXPECT_EQ(static_cast<int64_t>(result.cloud.size()), expected_total);
  // Every pixel is perfectly consistent, so the search always tightens: t ends at the top.
  EXPECT_EQ(result.summary.log_scale, 2.0 - 1.0 / 256);
  EXPECT_EQ(result.summary.rounds.size(), 10u);
  EXPECT_EQ(result.summary.passes, 2);
  ASSERT_TRUE(result.cloud.HasNormals());
  ASSERT_TRUE(result.cloud.HasColors());
  for (size_t i = 0; i < result.cloud.size(); ++i) {
    ASSERT_NEAR(result.cloud.points[i].z(), kZ, 1e-4) << i;
    ASSERT_GT(-result.cloud.normals[i].z(), 0.999) << i;  // facing the cameras (at z = 0)
  }
  // First point of view 0: the first kept pixel in row-major order; colour = (4x, 5y, 7) up to the
  // authors' uint8(rgb/255*255) truncation.
  int first_x = -1, first_y = -1;
  for (int y = 0; y < kH && first_x < 0; ++y) {
    for (int x = 0; x < kW; ++x) {
      int count = 0;
      for (int s : views[0].sources) {
        const double xs = x - 3 * views[s].cx, ys = y - 3 * views[s].cy;
        count += xs >= 0 && xs <= kW - 1 && ys >= 0 && ys <= kH - 1;
      }
      if (count >= 2) {
        first_x = x;
        first_y = y;
        break;
      }
    }
  }
  ASSERT_GE(first_x, 0);
  const auto& c = result.cloud.colors[0];
  EXPECT_NEAR(c[0], 4 * first_x, 1);
  EXPECT_NEAR(c[1], 5 * first_y, 1);
  EXPECT_NEAR(c[2], 7, 1);
  EXPECT_NEAR(result.cloud.points[0].x(), (first_x - kW / 2.0) * kZ / kF, 1e-4);
  EXPECT_NEAR(result.cloud.points[0].y(), (first_y - kH / 2.0) * kZ / kF, 1e-4);
}

TEST(Fusion, FixedModeOnThePlaneMatchesTheKnownAnswer) {
  const std::string dir = testing::CreateTestDir("fusion_plane_fixed");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views);
  FusionOptions options = Quiet();
  options.mode = FusionMode::kFixed;
  options.geo_mask_thres = 2;
  const FusionResult result = FuseDepthMaps(LoadScene(dir), options);
  for (int v = 0; v < 5; ++v) EXPECT_EQ(result.summary.views[v].kept, ExpectedKept(views, v, views[v].sources));
  options.geo_mask_thres = 4;  // all four sources: only the centre region where every shift stays inside
  const FusionResult strict = FuseDepthMaps(LoadScene(dir), options);
  EXPECT_EQ(strict.summary.views[0].kept, (kW - 6) * (kH - 6));
  EXPECT_EQ(strict.summary.passes, 1);
}

TEST(Fusion, FixedModeConfidenceThreshold) {
  const std::string dir = testing::CreateTestDir("fusion_confidence");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views);
  const FusionInput input = WithHalfConfidence(dir, LoadScene(dir), 0.1f, 0.9f);
  FusionOptions options = Quiet();
  options.mode = FusionMode::kFixed;
  options.geo_mask_thres = 4;
  options.photo_thres = 0.3;
  const FusionSummary summary = RunFusion(input, options, dir + "/out");
  // Geometric region x in [3, 60], y in [3, 44]; the confidence keeps x >= 32 only.
  EXPECT_EQ(summary.views[0].kept, (kW - 3 - kW / 2) * (kH - 6));
  const cv::Mat geo = io::ReadImageGray(dir + "/out/mask/" + Id(0) + "_geo.png");
  const cv::Mat fin = io::ReadImageGray(dir + "/out/mask/" + Id(0) + "_final.png");
  EXPECT_EQ(cv::countNonZero(geo), (kW - 6) * (kH - 6));
  EXPECT_EQ(cv::countNonZero(fin), summary.views[0].kept);
  EXPECT_EQ(geo.at<uint8_t>(10, 10), 255);
  EXPECT_EQ(fin.at<uint8_t>(10, 10), 0);
  EXPECT_EQ(fin.at<uint8_t>(10, 40), 255);
}

TEST(Fusion, OutlierViewIsRejectedAndDoesNotHurtTheOthers) {
  const std::string dir = testing::CreateTestDir("fusion_outlier");
  std::vector<SyntheticView> views = CrossScene();
  SyntheticView outlier;
  outlier.cx = 0.5;
  outlier.cy = 0.5;
  outlier.depth_scale = 1.3;
  outlier.sources = {0, 1, 2, 3, 4};
  views.push_back(outlier);
  for (int v = 0; v < 5; ++v) views[v].sources.push_back(5);
  WriteScene(dir, views);
  for (FusionMode mode : {FusionMode::kDynamic, FusionMode::kFixed}) {
    FusionOptions options = Quiet();
    options.mode = mode;
    options.geo_mask_thres = 2;
    const FusionResult result = FuseDepthMaps(LoadScene(dir), options);
    EXPECT_EQ(result.summary.views[5].kept, 0) << FusionModeName(mode);
    for (int v = 0; v < 5; ++v) {
      std::vector<int> good(views[v].sources.begin(), views[v].sources.end() - 1);
      EXPECT_EQ(result.summary.views[v].kept, ExpectedKept(views, v, good)) << FusionModeName(mode) << " view " << v;
    }
    for (const auto& p : result.cloud.points) ASSERT_NEAR(p.z(), kZ, 1e-4);
  }
}

TEST(Fusion, MissingDepthMapIsSkippedWithAWarningNamingIt) {
  const std::string dir = testing::CreateTestDir("fusion_missing");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views);
  const std::string missing = dir + "/depth/" + Id(3) + ".pfm";
  std::remove(missing.c_str());
  ::testing::internal::CaptureStderr();
  const FusionResult result = FuseDepthMaps(LoadScene(dir), Quiet());
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find(missing), std::string::npos) << log;
  EXPECT_FALSE(result.summary.views[3].fused);
  EXPECT_NE(result.summary.views[3].skipped.find(missing), std::string::npos);
  for (int v : {0, 1, 2, 4}) {
    std::vector<int> sources;
    for (int s : views[v].sources) {
      if (s != 3) sources.push_back(s);
    }
    EXPECT_TRUE(result.summary.views[v].fused);
    EXPECT_EQ(result.summary.views[v].num_sources, 3);
    EXPECT_EQ(result.summary.views[v].kept, ExpectedKept(views, v, sources)) << v;
  }
}

TEST(Fusion, CorruptDepthMapIsSkippedOrReported) {
  const std::string dir = testing::CreateTestDir("fusion_corrupt");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views);
  const std::string corrupt = dir + "/depth/" + Id(2) + ".pfm";
  {
    std::ofstream out(corrupt, std::ios::binary | std::ios::trunc);
    out << "Pf\n64 48\n-1.0\n" << std::string(100, 'x');  // truncated data
  }
  ::testing::internal::CaptureStderr();
  const FusionResult result = FuseDepthMaps(LoadScene(dir), Quiet());
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find(corrupt), std::string::npos) << log;
  EXPECT_FALSE(result.summary.views[2].fused);
  EXPECT_TRUE(result.summary.views[0].fused);
  EXPECT_GT(result.summary.views[0].kept, 0);

  FusionOptions strict = Quiet();
  strict.skip_bad_views = false;
  try {
    FuseDepthMaps(LoadScene(dir), strict);
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(corrupt), std::string::npos) << e.what();
  }
}

TEST(Fusion, ViewsWithoutSourcesAreSkipped) {
  const std::string dir = testing::CreateTestDir("fusion_nosources");
  std::vector<SyntheticView> views = CrossScene();
  views[4].sources.clear();
  WriteScene(dir, views);
  ::testing::internal::CaptureStderr();
  const FusionResult result = FuseDepthMaps(LoadScene(dir), Quiet());
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("no usable source views"), std::string::npos) << log;
  EXPECT_FALSE(result.summary.views[4].fused);
  EXPECT_EQ(result.summary.num_reference_views, 4);
  // View 4 still serves as a source of the others.
  EXPECT_EQ(result.summary.views[0].kept, ExpectedKept(views, 0, views[0].sources));
}

TEST(Fusion, MoreThanTenSourcesAreCapped) {
  const std::string dir = testing::CreateTestDir("fusion_cap");
  std::vector<SyntheticView> views(12);
  for (int v = 0; v < 12; ++v) {
    views[v].cx = (v % 4) * 0.5;
    views[v].cy = (v / 4) * 0.5;
    for (int s = 0; s < 12; ++s) {
      if (s != v) views[v].sources.push_back(s);
    }
  }
  WriteScene(dir, views);
  ::testing::internal::CaptureStderr();
  const FusionResult result = FuseDepthMaps(LoadScene(dir), Quiet());
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("only the first 10"), std::string::npos) << log;
  for (const ViewFusionStats& v : result.summary.views) EXPECT_EQ(v.num_sources, 10);
  EXPECT_GT(result.cloud.size(), 0u);
}

// The one-pass search must reproduce the authors' 10 recomputing rounds bit for bit, independently
// of the thread count and of the cache size (noise makes the search land inside the interval).
TEST(Fusion, OnePassSearchEqualsRecomputeAndIsStableAcrossThreadsAndCache) {
  const std::string dir = testing::CreateTestDir("fusion_search");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views, /*noise=*/0.002);
  const FusionInput input = LoadScene(dir);
  FusionOptions one_pass = Quiet();
  const FusionResult a = FuseDepthMaps(input, one_pass);
  FusionOptions recompute = Quiet();
  recompute.dynamic_search = DynamicSearch::kRecompute;
  recompute.num_threads = 1;
  recompute.max_cached_views = 2;
  const FusionResult b = FuseDepthMaps(input, recompute);
  EXPECT_GT(a.summary.log_scale, -2);
  EXPECT_LT(a.summary.log_scale, 1.9);
  EXPECT_EQ(a.summary.log_scale, b.summary.log_scale);
  ASSERT_EQ(a.summary.rounds.size(), b.summary.rounds.size());
  for (size_t r = 0; r < a.summary.rounds.size(); ++r) {
    EXPECT_EQ(a.summary.rounds[r].log_scale, b.summary.rounds[r].log_scale);
    EXPECT_EQ(a.summary.rounds[r].mean_kept_ratio, b.summary.rounds[r].mean_kept_ratio);
  }
  EXPECT_NEAR(a.summary.mean_kept_ratio, 0.25, 0.05);
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  for (size_t i = 0; i < a.cloud.size(); ++i) ASSERT_EQ(a.cloud.points[i], b.cloud.points[i]) << i;
  EXPECT_EQ(b.summary.passes, 10);
  EXPECT_LE(b.summary.cache.peak_entries, 2);
  EXPECT_GT(b.summary.cache.evictions, 0);
}

TEST(Fusion, RunFusionWritesCloudMasksAndSummary) {
  const std::string dir = testing::CreateTestDir("fusion_run");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views);
  const FusionSummary summary = RunFusion(LoadScene(dir), Quiet(), dir + "/out");
  const io::PointCloud cloud = io::ReadPointCloudPly(dir + "/out/fused.ply");
  EXPECT_EQ(static_cast<int64_t>(cloud.size()), summary.num_points);
  EXPECT_TRUE(cloud.HasNormals());
  EXPECT_TRUE(cloud.HasColors());
  for (int v = 0; v < 5; ++v) {
    const cv::Mat mask = io::ReadImageGray(dir + "/out/mask/" + Id(v) + "_final.png");
    EXPECT_EQ(cv::countNonZero(mask), summary.views[v].kept);
    EXPECT_TRUE(FileExists(dir + "/out/mask/" + Id(v) + "_geo.png"));
  }
  const nlohmann::json j = nlohmann::json::parse(ReadFileText(dir + "/out/fusion_summary.json"));
  EXPECT_EQ(j["mode"], "dynamic");
  EXPECT_EQ(j["num_points"].get<int64_t>(), summary.num_points);
  EXPECT_DOUBLE_EQ(j["log_scale"].get<double>(), summary.log_scale);
  int64_t total = 0;
  for (const auto& v : j["views"]) total += v["kept"].get<int64_t>();
  EXPECT_EQ(total, summary.num_points);
  EXPECT_EQ(j["rounds"].size(), 10u);
}

TEST(Fusion, DynamicConfidenceTestComesAfterTheSearch) {
  const std::string dir = testing::CreateTestDir("fusion_dynamic_confidence");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views, /*noise=*/0.002);
  const FusionInput input = WithHalfConfidence(dir, LoadScene(dir), 0.5f, 0.95f);
  const FusionSummary authors = RunFusion(input, Quiet(), dir + "/authors");  // the map is not read
  FusionOptions options = Quiet();
  options.dynamic_min_confidence = 0.9;
  const FusionSummary gated = RunFusion(input, options, dir + "/gated");
  // The search sees the geometric test alone: same t, rounds and geometric masks.
  EXPECT_EQ(gated.log_scale, authors.log_scale);
  ASSERT_EQ(gated.rounds.size(), authors.rounds.size());
  for (size_t r = 0; r < gated.rounds.size(); ++r) {
    EXPECT_EQ(gated.rounds[r].mean_kept_ratio, authors.rounds[r].mean_kept_ratio);
  }
  EXPECT_EQ(gated.views[0].geo_kept, authors.views[0].kept);
  // View 0 keeps exactly the authors' pixels of its confident right half; the others (no map) all.
  const cv::Mat authors_mask = io::ReadImageGray(dir + "/authors/mask/" + Id(0) + "_final.png");
  const int right_half = cv::countNonZero(authors_mask.colRange(kW / 2, kW));
  EXPECT_GT(right_half, 0);
  EXPECT_LT(right_half, authors.views[0].kept);
  EXPECT_EQ(gated.views[0].kept, right_half);
  const cv::Mat gated_mask = io::ReadImageGray(dir + "/gated/mask/" + Id(0) + "_final.png");
  EXPECT_EQ(cv::countNonZero(gated_mask.colRange(0, kW / 2)), 0);
  for (int v = 1; v < 5; ++v) EXPECT_EQ(gated.views[v].kept, authors.views[v].kept) << "view " << v;
  EXPECT_LT(gated.mean_kept_ratio, authors.mean_kept_ratio);
  const nlohmann::json j = nlohmann::json::parse(ReadFileText(dir + "/gated/fusion_summary.json"));
  EXPECT_DOUBLE_EQ(j["options"]["min_confidence"].get<double>(), 0.9);
  EXPECT_EQ(j["views"][0]["geo_kept"].get<int64_t>(), authors.views[0].kept);
}

TEST(Fusion, FlatImageRegionsFailTheTextureTest) {
  const std::string dir = testing::CreateTestDir("fusion_texture");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views);
  // View 0's left half becomes one flat grey: a 7x7 window centred at x <= 28 sees no texture.
  cv::Mat rgb = io::ReadImageRgb(dir + "/scan/images/" + Id(0) + ".png");
  rgb.colRange(0, kW / 2).setTo(cv::Scalar(100, 100, 100));
  io::WriteImageRgb(dir + "/scan/images/" + Id(0) + ".png", rgb);
  const FusionInput input = LoadScene(dir);
  FusionOptions options = Quiet();
  options.mode = FusionMode::kFixed;
  options.geo_mask_thres = 4;  // kept: x, y in [3, kW - 4] x [3, kH - 4]
  options.texture_window = 7;
  const FusionSummary plain = RunFusion(input, options, dir + "/plain");
  EXPECT_EQ(plain.views[0].kept, (kW - 6) * (kH - 6));
  options.min_texture = 1.0;
  const FusionSummary textured = RunFusion(input, options, dir + "/textured");
  EXPECT_EQ(textured.views[0].geo_kept, (kW - 6) * (kH - 6));
  EXPECT_EQ(textured.views[0].kept, (kW - 3 - (kW / 2 - 3)) * (kH - 6));  // x in [29, 60]
  const cv::Mat mask = io::ReadImageGray(dir + "/textured/mask/" + Id(0) + "_final.png");
  EXPECT_EQ(mask.at<uint8_t>(20, 28), 0);
  EXPECT_EQ(mask.at<uint8_t>(20, 29), 255);
  // The gradient elsewhere has a deviation of about 6 grey levels: the other views lose nothing.
  for (int v = 1; v < 5; ++v) EXPECT_EQ(textured.views[v].kept, plain.views[v].kept) << "view " << v;
  options.min_texture = 8.0;  // above the gradient's deviation: only the windows across view 0's edge pass
  const FusionSummary strict = RunFusion(input, options, dir + "/strict");
  for (int v = 1; v < 5; ++v) EXPECT_EQ(strict.views[v].kept, 0) << "view " << v;
  EXPECT_GT(strict.views[0].kept, 0);
  EXPECT_LE(strict.views[0].kept, 6 * (kH - 6));  // x in [29, 34]
}

TEST(Fusion, SearchFloorStopsTheLoosening) {
  const std::string dir = testing::CreateTestDir("fusion_search_floor");
  const std::vector<SyntheticView> views = CrossScene();
  WriteScene(dir, views, /*noise=*/0.03);  // so noisy that the authors' search loosens far
  const FusionInput input = LoadScene(dir);
  const FusionResult authors = FuseDepthMaps(input, Quiet());
  ASSERT_LT(authors.summary.log_scale, -0.75);
  FusionOptions options = Quiet();
  FusionLimits given;
  given.min_confidence = 0.0;
  given.min_texture = 0.0;
  SetFusionLimits(&options, /*colmap_workspace=*/true, given);
  EXPECT_EQ(options.dynamic_log_scale_min, RealSceneFusionDefaults::kMinLogScale);
  const FusionResult floored = FuseDepthMaps(input, options);
  EXPECT_GE(floored.summary.log_scale, -0.5);
  EXPECT_LT(floored.summary.log_scale, -0.49);  // still wants looser: it ends at the floor
  EXPECT_LT(floored.summary.mean_kept_ratio, authors.summary.mean_kept_ratio);
  EXPECT_LT(floored.cloud.size(), authors.cloud.size());
}

TEST(Fusion, LimitsDefaultByInputAndYieldToGivenValues) {
  FusionOptions options;
  SetFusionLimits(&options, /*colmap_workspace=*/true, FusionLimits());
  EXPECT_EQ(options.dynamic_log_scale_min, -0.5);
  EXPECT_EQ(options.dynamic_min_confidence, 0.9);
  EXPECT_EQ(options.min_texture, 1.0);
  EXPECT_TRUE(options.UsesConfidence());
  SetFusionLimits(&options, /*colmap_workspace=*/false, FusionLimits());
  EXPECT_EQ(options.dynamic_log_scale_min, -2.0);
  EXPECT_EQ(options.dynamic_min_confidence, 0.0);
  EXPECT_EQ(options.min_texture, 0.0);
  EXPECT_FALSE(options.UsesConfidence());
  FusionLimits given;
  given.min_log_scale = -1.0;
  given.min_confidence = 0.0;
  SetFusionLimits(&options, /*colmap_workspace=*/true, given);
  EXPECT_EQ(options.dynamic_log_scale_min, -1.0);
  EXPECT_EQ(options.dynamic_min_confidence, 0.0);
  EXPECT_EQ(options.min_texture, 1.0);
  options.dynamic_min_confidence = 1.0;
  EXPECT_THROW(options.Check(), Error);
  options = FusionOptions();
  options.texture_window = 4;
  EXPECT_THROW(options.Check(), Error);
}

TEST(Fusion, BadOptionsAndInputsThrow) {
  FusionOptions options;
  options.max_source_views = 11;
  EXPECT_THROW(options.Check(), Error);
  options = FusionOptions();
  options.geo_pixel_thres = 0;
  EXPECT_THROW(options.Check(), Error);
  EXPECT_THROW(FuseDepthMaps(FusionInput(), FusionOptions()), Error);
  DtuLayoutOptions layout;
  layout.scan_dir = "/nonexistent/scan";
  layout.depth_dir = "/nonexistent/depth";
  EXPECT_THROW(BuildFusionInputFromDtu(layout), DataError);
}

}  // namespace
}  // namespace igev::fusion
