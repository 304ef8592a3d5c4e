#include "eval/dtu_eval.h"

#include <gtest/gtest.h>
#include <matio.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <algorithm>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include "eval/dtu_eval_run.h"
#include "eval/mat_reader.h"
#include "eval/point_search.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/point_cloud.h"
#include "tests/testing.h"

namespace igev::eval {
namespace {

// ---------------------------------------------------------------------------------------------
// Helpers

// A square grid of `spacing` on z = z0 covering [0, extent]^2.
std::vector<Eigen::Vector3d> Grid(double extent, double spacing, double z0) {
  std::vector<Eigen::Vector3d> points;
  const int n = static_cast<int>(std::round(extent / spacing));
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) points.emplace_back(i * spacing, j * spacing, z0);
  }
  return points;
}

// Ground truth of a synthetic scan: STL grid on z = 0 over [0, 20]^2 at 0.5 mm, BB [-1, 21]^2 x [-5, 5]
// with 1 mm voxels all observed, plane z > -1 (every STL point is above it).
DtuGroundTruth PlaneGroundTruth(int scan = 1) {
  DtuGroundTruth gt;
  gt.scan = scan;
  gt.stl_points = Grid(20, 0.5, 0);
  DtuObsMask& obs = gt.obs_mask;
  obs.bb_min = Eigen::Vector3d(-1, -1, -5);
  obs.bb_max = Eigen::Vector3d(21, 21, 5);
  obs.res = 1;
  obs.dims = Eigen::Vector3i(23, 23, 11);
  obs.mask.assign(23 * 23 * 11, 1);
  gt.plane = Eigen::Vector4d(0, 0, 1, 1);
  return gt;
}

std::vector<Eigen::Vector3f> ToFloat(const std::vector<Eigen::Vector3d>& points) {
  std::vector<Eigen::Vector3f> out;
  for (const Eigen::Vector3d& p : points) out.push_back(p.cast<float>());
  return out;
}

void WriteCloud(const std::string& path, const std::vector<Eigen::Vector3d>& points) {
  io::PointCloud cloud;
  cloud.points = ToFloat(points);
  io::WritePointCloudPly(path, cloud);
}

// Writes a scan of PlaneGroundTruth in the DTU layout under gt_dir.
void WriteGroundTruth(const std::string& gt_dir, const DtuGroundTruth& gt) {
  CreateDirs(JoinPath(gt_dir, "Points/stl"));
  CreateDirs(JoinPath(gt_dir, "ObsMask"));
  WriteCloud(DtuStlPath(gt_dir, gt.scan), gt.stl_points);
  WriteDtuObsMask(DtuObsMaskPath(gt_dir, gt.scan), gt.obs_mask);
  WriteDtuPlane(DtuPlanePath(gt_dir, gt.scan), gt.plane);
}

// Brute-force greedy thinning, straight from the port's loop (each alive point removes its neighbours).
std::vector<uint32_t> BruteForceThinning(const std::vector<Eigen::Vector3d>& points, double radius) {
  std::vector<uint8_t> mask(points.size(), 1);
  for (size_t i = 0; i < points.size(); ++i) {
    if (!mask[i]) continue;
    for (size_t j = 0; j < points.size(); ++j) {
      const Eigen::Vector3d d = points[i] - points[j];
      if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= radius * radius) mask[j] = 0;
    }
    mask[i] = 1;
  }
  std::vector<uint32_t> kept;
  for (size_t i = 0; i < points.size(); ++i) {
    if (mask[i]) kept.push_back(static_cast<uint32_t>(i));
  }
  return kept;
}

// ---------------------------------------------------------------------------------------------
// Parity with the public port's figures (../shared/fixtures/dtu_eval/expected.txt)

struct ExpectedLine {
  std::string cloud;
  std::map<std::string, double> values;
};

std::vector<ExpectedLine> ParseExpected(const std::string& path) {
  std::vector<ExpectedLine> lines;
  std::istringstream in(ReadFileText(path));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    ExpectedLine e;
    fields >> e.cloud;
    std::string field;
    while (fields >> field) {
      const size_t eq = field.find('=');
      THROW_CHECK_NE(eq, std::string::npos) << field;
      e.values[field.substr(0, eq)] = std::stod(field.substr(eq + 1));
    }
    lines.push_back(e);
  }
  return lines;
}

// Number of point pairs whose distance lies within `band` of `radius` (x-sorted sweep).
size_t NearRadiusPairs(const std::vector<Eigen::Vector3d>& points, double radius, double band) {
  std::vector<Eigen::Vector3d> p = points;
  std::sort(p.begin(), p.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a[0] < b[0]; });
  size_t count = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    for (size_t j = i + 1; j < p.size() && p[j][0] - p[i][0] <= radius + band; ++j) {
      if (std::abs((p[i] - p[j]).norm() - radius) < band) ++count;
    }
  }
  return count;
}

TEST(DtuEval, MatchesPythonPortOnFixtures) {
  IGEV_SHARED_OR_SKIP(dir, "fixtures/dtu_eval");
  const std::vector<ExpectedLine> expected = ParseExpected(JoinPath(dir, "expected.txt"));
  ASSERT_EQ(expected.size(), 4u);
  const DtuGroundTruth gt = ReadDtuGroundTruth(dir, 1);
  for (const ExpectedLine& e : expected) {
    SCOPED_TRACE(e.cloud + " density " + std::to_string(e.values.at("density")));
    DtuEvalOptions options;
    options.downsample_density = e.values.at("density");
    options.patch_size = e.values.at("patch");
    options.max_dist = e.values.at("max_dist");
    const std::string path = JoinPath(dir, e.cloud);
    const std::vector<Eigen::Vector3d> cloud = ReadDtuPrediction(path, options);
    const DtuScanMetrics m = EvaluateDtuPoints(cloud, gt, options, path);
    EXPECT_EQ(m.n_input, static_cast<size_t>(e.values.at("n_input")));
    EXPECT_EQ(m.n_gt_above, static_cast<size_t>(e.values.at("n_gt_above")));
    // The thinning counts must match exactly, with one documented exception: when two points of the
    // (float32) file lie within float32 rounding of the radius of each other, whether one removes the
    // other depends on the last bit of their coordinates, and the reference evidently ran on the
    // coordinates before they were rounded to float32 (cloud_jitter at density 1.0 has a pair at
    // 1 + 1.6e-5 mm; a brute-force thinning of the file agrees with ours, see PointSearch tests).
    // Such a line may differ by one point, no more.
    double max_abs = 0;
    for (const Eigen::Vector3d& x : cloud) max_abs = std::max(max_abs, x.cwiseAbs().maxCoeff());
    const double band = 2 * std::sqrt(3.0) * std::ldexp(1.0, std::ilogb(max_abs) - 24);  // 2 half-ulps per axis
    const long slack = m.n_down == static_cast<size_t>(e.values.at("n_down"))
                           ? 0
                           : std::min<long>(1, static_cast<long>(NearRadiusPairs(cloud, options.downsample_density, band)));
    if (slack > 0) {
      std::cout << "note: " << e.cloud << " at density " << options.downsample_density << ": n_down " << m.n_down
                << " vs " << e.values.at("n_down") << ", explained by point pairs within " << band
                << " mm of the radius\n";
    }
    EXPECT_LE(std::labs(static_cast<long>(m.n_down) - static_cast<long>(e.values.at("n_down"))), slack);
    EXPECT_LE(std::labs(static_cast<long>(m.n_in_bb) - static_cast<long>(e.values.at("n_in_bb"))), slack);
    EXPECT_LE(std::labs(static_cast<long>(m.n_in_obs) - static_cast<long>(e.values.at("n_in_obs"))), slack);
    // The expected figures are printed with 6 decimals; 1e-4 relative is the stated tolerance.
    EXPECT_NEAR(m.accuracy, e.values.at("accuracy"), 1e-4 * e.values.at("accuracy"));
    EXPECT_NEAR(m.completeness, e.values.at("completeness"), 1e-4 * e.values.at("completeness"));
    EXPECT_NEAR(m.overall, e.values.at("overall"), 1e-4 * e.values.at("overall"));
    EXPECT_GT(m.n_acc, 0u);
    EXPECT_LE(m.n_acc, m.n_in_obs);
    EXPECT_LE(m.n_comp, m.n_gt_above);
    EXPECT_GT(m.accuracy_median, 0);
    EXPECT_GT(m.completeness_median, 0);
  }
}

TEST(DtuEval, ShuffledOrderIsSeededAndCloseToInputOrder) {
  IGEV_SHARED_OR_SKIP(dir, "fixtures/dtu_eval");
  const DtuGroundTruth gt = ReadDtuGroundTruth(dir, 1);
  const std::string path = JoinPath(dir, "cloud_jitter.ply");
  DtuEvalOptions options;
  const std::vector<Eigen::Vector3d> cloud = ReadDtuPrediction(path, options);
  const DtuScanMetrics ordered = EvaluateDtuPoints(cloud, gt, options, path);
  options.shuffle_seed = 7;
  const DtuScanMetrics a = EvaluateDtuPoints(cloud, gt, options, path);
  const DtuScanMetrics b = EvaluateDtuPoints(cloud, gt, options, path);
  options.shuffle_seed = 8;
  const DtuScanMetrics c = EvaluateDtuPoints(cloud, gt, options, path);
  EXPECT_EQ(a.n_down, b.n_down);
  EXPECT_EQ(a.accuracy, b.accuracy);
  EXPECT_EQ(a.completeness, b.completeness);
  // Another visiting order keeps a different subset, but the scores agree closely.
  EXPECT_TRUE(a.n_down != ordered.n_down || a.accuracy != ordered.accuracy);
  EXPECT_TRUE(a.n_down != c.n_down || a.accuracy != c.accuracy);
  EXPECT_NEAR(a.overall, ordered.overall, 0.01 * ordered.overall);
}

// ---------------------------------------------------------------------------------------------
// Hand-computable cases

TEST(DtuEval, ShiftedPlaneHasAccuracyAndCompletenessOfTheShift) {
  const DtuGroundTruth gt = PlaneGroundTruth();
  for (double d : {0.3, 1.0, 2.5}) {
    SCOPED_TRACE(d);
    DtuEvalOptions options;
    const DtuScanMetrics m = EvaluateDtuPoints(Grid(20, 0.5, d), gt, options, "plane");
    EXPECT_EQ(m.n_input, 41u * 41u);
    EXPECT_EQ(m.n_down, 41u * 41u);  // 0.5 mm spacing survives the 0.2 mm thinning
    EXPECT_EQ(m.n_in_bb, m.n_down);
    EXPECT_EQ(m.n_in_obs, m.n_down);
    EXPECT_EQ(m.n_gt_above, gt.stl_points.size());
    EXPECT_NEAR(m.accuracy, d, 1e-12);
    EXPECT_NEAR(m.completeness, d, 1e-12);
    EXPECT_NEAR(m.overall, d, 1e-12);
    EXPECT_NEAR(m.accuracy_median, d, 1e-12);
    EXPECT_NEAR(m.completeness_median, d, 1e-12);
  }
}

TEST(DtuEval, ThinningReducesADenseCloudToTheRadius) {
  const DtuGroundTruth gt = PlaneGroundTruth();
  DtuEvalOptions options;
  options.downsample_density = 0.45;
  // 0.1 mm grid at z = 1: with radius 0.45 the greedy pass keeps every 5th row and column.
  const std::vector<Eigen::Vector3d> dense = Grid(20, 0.1, 1.0);
  const DtuScanMetrics m = EvaluateDtuPoints(dense, gt, options, "dense");
  EXPECT_EQ(m.n_input, 201u * 201u);
  EXPECT_EQ(m.n_down, 41u * 41u);
  EXPECT_NEAR(m.accuracy, 1.0, 1e-9);  // the kept points lie on the GT grid, 1 mm above it
  EXPECT_NEAR(m.completeness, 1.0, 1e-9);
}

TEST(DtuEval, DistancesBeyondMaxDistAreDropped) {
  DtuGroundTruth gt = PlaneGroundTruth();
  std::vector<Eigen::Vector3d> prediction = Grid(20, 0.5, 1.0);
  // Outliers at z = 4 straight above STL points, inside the box and mask: distance exactly 4.
  for (int i = 0; i < 100; ++i) prediction.emplace_back(0.5 * (i % 40), 10 + 0.5 * (i / 40), 4.0);
  DtuEvalOptions options;
  options.max_dist = 3.5;
  // STL points (above the plane) ~56 mm away from every prediction point must not enter the
  // completeness.
  for (int i = 0; i < 50; ++i) gt.stl_points.emplace_back(60 + i, 60, 0);
  const DtuScanMetrics m = EvaluateDtuPoints(prediction, gt, options, "outliers");
  EXPECT_EQ(m.n_in_obs, 41u * 41u + 100u);
  EXPECT_EQ(m.n_acc, 41u * 41u);
  EXPECT_NEAR(m.accuracy, 1.0, 1e-12);
  EXPECT_EQ(m.n_gt_above, 41u * 41u + 50u);
  EXPECT_EQ(m.n_comp, 41u * 41u);
  EXPECT_NEAR(m.completeness, 1.0, 1e-12);

  // With max_dist above the outliers they count: mean of 1681 ones and 100 fours.
  options.max_dist = 20;
  const DtuScanMetrics all = EvaluateDtuPoints(prediction, gt, options, "outliers");
  EXPECT_NEAR(all.accuracy, (41.0 * 41.0 + 400.0) / (41.0 * 41.0 + 100.0), 1e-12);
  // A distance of exactly max_dist is dropped (< max_dist, not <=).
  options.max_dist = 4.0;
  const DtuScanMetrics at = EvaluateDtuPoints(prediction, gt, options, "outliers");
  EXPECT_EQ(at.n_acc, 41u * 41u);
}

TEST(DtuEval, OnlyStlPointsAboveThePlaneEnterCompleteness) {
  DtuGroundTruth gt = PlaneGroundTruth();
  // The plane z > 0.5 (P = (0, 0, 2, -1)): the z = 0 grid is below it, the added STL points at z = 3
  // over half of the area are above it.
  gt.plane = Eigen::Vector4d(0, 0, 2, -1);
  const std::vector<Eigen::Vector3d> upper = Grid(10, 0.5, 3.0);
  gt.stl_points.insert(gt.stl_points.end(), upper.begin(), upper.end());
  const DtuScanMetrics m = EvaluateDtuPoints(Grid(20, 0.5, 1.0), gt, DtuEvalOptions(), "plane");
  EXPECT_EQ(m.n_gt_above, upper.size());
  EXPECT_NEAR(m.completeness, 2.0, 1e-12);  // z = 3 points to the z = 1 grid
  // The accuracy still uses all STL points: the z = 0 grid is 1 mm away.
  EXPECT_NEAR(m.accuracy, 1.0, 1e-12);
  // A point exactly on the plane (P . [X;1] == 0) is not above it.
  gt.stl_points.emplace_back(5, 5, 0.5);
  EXPECT_EQ(EvaluateDtuPoints(Grid(20, 0.5, 1.0), gt, DtuEvalOptions(), "plane").n_gt_above, upper.size());
}

TEST(DtuEval, ObservationMaskAndBoxSelectPredictionPoints) {
  DtuGroundTruth gt = PlaneGroundTruth();
  DtuObsMask& obs = gt.obs_mask;
  // Unobserve the voxels of x >= 10 mm (voxel i = round(x + 1) >= 11).
  for (int k = 0; k < obs.dims[2]; ++k) {
    for (int j = 0; j < obs.dims[1]; ++j) {
      for (int i = 11; i < obs.dims[0]; ++i) obs.mask[i + obs.dims[0] * (j + obs.dims[1] * k)] = 0;
    }
  }
  // x = 9.5 lies on a voxel boundary: round(10.5) = 10 (half to even) is observed; MATLAB's
  // round-half-away would give 11.
  std::vector<Eigen::Vector3d> prediction = Grid(20, 0.5, 1.0);
  DtuEvalOptions options;
  options.patch_size = 10;
  // Box: [BB_min - patch, BB_max + 2 patch) = x in [-11, 41). Points at x = 35 are in the box (and
  // serve the completeness), points at x = -30 are not.
  prediction.emplace_back(35, 5, 0);
  prediction.emplace_back(-30, 5, 0);
  gt.stl_points.emplace_back(35, 5, 0.5);
  gt.stl_points.emplace_back(-30, 5, 0.5);
  const DtuScanMetrics m = EvaluateDtuPoints(prediction, gt, options, "masked");
  EXPECT_EQ(m.n_in_bb, 41u * 41u + 1u);
  // Observed columns x = 0 .. 9.5 (20 of them).
  EXPECT_EQ(m.n_in_obs, 20u * 41u);
  EXPECT_NEAR(m.accuracy, 1.0, 1e-12);
  // Completeness: the grid sees 1 mm, the STL point at x = 35 sees 0.5 mm (to the in-box point),
  // the one at x = -30 is 30 mm away from every in-box point and is dropped.
  EXPECT_EQ(m.n_comp, 41u * 41u + 1u);
  EXPECT_NEAR(m.completeness, (41.0 * 41.0 + 0.5) / (41.0 * 41.0 + 1.0), 1e-12);
}

TEST(DtuEval, MeshModeSamplesTrianglesLikeThePort) {
  io::TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 2, 2}};
  mesh.triangles = {{0, 1, 2}, {0, 0, 3}};  // the second one is degenerate
  const std::vector<Eigen::Vector3d> points = SampleMeshDtu(mesh, 0.2);
  // thr = 0.2, n1 = n2 = 5: samples ((i+0.5)/5, (j+0.5)/5) with i + j <= 3 -> 10.
  ASSERT_EQ(points.size(), 4u + 10u);
  EXPECT_EQ(points[3], Eigen::Vector3d(2, 2, 2));  // vertices first, unreferenced ones included
  EXPECT_NEAR((points[4] - Eigen::Vector3d(0.1, 0.1, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((points[5] - Eigen::Vector3d(0.1, 0.3, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((points[13] - Eigen::Vector3d(0.7, 0.1, 0)).norm(), 0, 1e-15);
  for (size_t i = 4; i < points.size(); ++i) EXPECT_LT(points[i][0] + points[i][1], 1.0);
}

TEST(DtuEval, MeshModeOnAShiftedPlaneMesh) {
  const std::string dir = testing::CreateTestDir("dtu_mesh");
  io::TriangleMesh mesh;
  // Two triangles covering [0, 20]^2 at z = 1.5.
  mesh.vertices = {{0, 0, 1.5f}, {20, 0, 1.5f}, {20, 20, 1.5f}, {0, 20, 1.5f}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  const std::string path = JoinPath(dir, "mesh.ply");
  io::WriteTriangleMeshPly(path, mesh);
  DtuEvalOptions options;
  options.mode = DtuEvalMode::kMesh;
  const std::vector<Eigen::Vector3d> points = ReadDtuPrediction(path, options);
  EXPECT_GT(points.size(), 8000u);
  for (const Eigen::Vector3d& p : points) EXPECT_NEAR(p[2], 1.5, 1e-6);
  const DtuScanMetrics m = EvaluateDtuPoints(points, PlaneGroundTruth(), options, path);
  EXPECT_NEAR(m.accuracy, 1.5, 0.05);  // the samples sit on the plane; the NN is ~straight below
  EXPECT_GE(m.accuracy, 1.5 - 1e-6);
  EXPECT_NEAR(m.completeness, 1.5, 0.02);
  // A vertex-only file in mesh mode is a clear error, not a crash.
  const std::string cloud_path = JoinPath(dir, "cloud.ply");
  WriteCloud(cloud_path, Grid(2, 0.5, 0));
  testing::ExpectDataErrorMentioning([&] { ReadDtuPrediction(cloud_path, options); }, {cloud_path, "triangles"});
}

TEST(DtuEval, ErrorColoursFollowThePort) {
  using C = std::array<uint8_t, 3>;
  EXPECT_EQ(DtuErrorColor(-1, 10, 20), (C{0, 0, 255}));     // not evaluated: blue
  EXPECT_EQ(DtuErrorColor(0, 10, 20), (C{255, 255, 255}));  // exact: white
  EXPECT_EQ(DtuErrorColor(5, 10, 20), (C{255, 128, 128}));  // half way: round(127.5) = 128
  EXPECT_EQ(DtuErrorColor(15, 10, 20), (C{255, 0, 0}));     // saturated: red
  EXPECT_EQ(DtuErrorColor(20, 10, 20), (C{0, 255, 0}));     // dropped: green
}

// ---------------------------------------------------------------------------------------------
// Search structures against brute force

TEST(PointSearch, GreedyThinningMatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 3);
  for (int trial = 0; trial < 4; ++trial) {
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 3000; ++i) points.emplace_back(u(rng), u(rng), trial < 2 ? u(rng) * 0.1 : u(rng));
    // Duplicates and exact-radius pairs: 0.25 is exact in binary, so d^2 == r^2 exactly.
    points.push_back(points[10]);
    points.emplace_back(points[20][0] + 0.25, points[20][1], points[20][2]);
    if (trial == 3) points.emplace_back(1e7, -1e9, 3e12);  // far outliers: compressed grid axes
    if (trial == 3) points.emplace_back(1e7 + 0.1, -1e9, 3e12);
    const double radius = trial == 1 ? 0.25 : 0.2;
    SCOPED_TRACE(trial);
    EXPECT_EQ(GreedyRadiusThinning(points, radius, 2), BruteForceThinning(points, radius));
    EXPECT_EQ(GreedyRadiusThinning(points, radius, 1), BruteForceThinning(points, radius));
  }
  // The boundary is inclusive: two points exactly one radius apart keep only the first.
  EXPECT_EQ(GreedyRadiusThinning({{0, 0, 0}, {0.25, 0, 0}}, 0.25), (std::vector<uint32_t>{0}));
  EXPECT_EQ(GreedyRadiusThinning({{0, 0, 0}, {0.26, 0, 0}}, 0.25), (std::vector<uint32_t>{0, 1}));
  // The visiting order decides: the middle point removes both neighbours when visited first.
  EXPECT_EQ(GreedyRadiusThinning({{0.2, 0, 0}, {0, 0, 0}, {0.4, 0, 0}}, 0.25), (std::vector<uint32_t>{0}));
  EXPECT_EQ(GreedyRadiusThinning({{0, 0, 0}, {0.2, 0, 0}, {0.4, 0, 0}}, 0.25), (std::vector<uint32_t>{0, 2}));
  EXPECT_TRUE(GreedyRadiusThinning({}, 0.2).empty());
  EXPECT_THROW(GreedyRadiusThinning({{0, 0, std::nan("")}}, 0.2), Error);
  EXPECT_THROW(GreedyRadiusThinning({{0, 0, 0}}, 0), Error);
}

TEST(PointSearch, NearestNeighbourMatchesBruteForce) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 10);
  std::vector<Eigen::Vector3d> reference, queries;
  for (int i = 0; i < 5000; ++i) reference.emplace_back(g(rng), g(rng), g(rng));
  for (int i = 0; i < 2000; ++i) queries.emplace_back(g(rng), g(rng), 2 * g(rng));
  const NearestNeighborIndex index(reference);
  const std::vector<double> d = index.Distances(queries, 2);
  ASSERT_EQ(d.size(), queries.size());
  for (size_t q = 0; q < queries.size(); ++q) {
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& r : reference) best = std::min(best, (queries[q] - r).squaredNorm());
    ASSERT_EQ(d[q], std::sqrt(best)) << q;
  }
  uint32_t nearest = 0;
  EXPECT_EQ(index.Nearest(reference[17], &nearest), 0.0);
  EXPECT_EQ(nearest, 17u);
  const std::vector<Eigen::Vector3d> empty;
  EXPECT_THROW(NearestNeighborIndex(empty).Distances(queries), Error);
}

// ---------------------------------------------------------------------------------------------
// MAT files

TEST(MatReader, ReadsTheFixtureMasks) {
  IGEV_SHARED_OR_SKIP(dir, "fixtures/dtu_eval");
  const DtuObsMask obs = ReadDtuObsMask(JoinPath(dir, "ObsMask/ObsMask1_10.mat"));
  EXPECT_EQ(obs.dims, Eigen::Vector3i(81, 36, 66));
  EXPECT_EQ(obs.bb_min, Eigen::Vector3d(-160, -70, 470));
  EXPECT_EQ(obs.bb_max, Eigen::Vector3d(160, 70, 730));
  EXPECT_EQ(obs.res, 4);
  size_t observed = 0;
  for (uint8_t v : obs.mask) observed += v;
  EXPECT_GT(observed, 0u);
  EXPECT_LT(observed, obs.mask.size());
  EXPECT_EQ(ReadDtuPlane(JoinPath(dir, "ObsMask/Plane1.mat")), Eigen::Vector4d(0, -1, 0, 58));
  // Stream overload.
  std::ifstream in(JoinPath(dir, "ObsMask/Plane1.mat"), std::ios::binary);
  EXPECT_EQ(ReadDtuPlane(in, "plane-stream"), Eigen::Vector4d(0, -1, 0, 58));
}

TEST(MatReader, RoundTripsCompressedAndUncompressed) {
  const std::string dir = testing::CreateTestDir("dtu_mat");
  DtuObsMask obs;
  obs.dims = Eigen::Vector3i(4, 3, 2);
  obs.mask.resize(24);
  for (size_t i = 0; i < obs.mask.size(); ++i) obs.mask[i] = (i * 7) % 3 == 0;
  obs.bb_min = Eigen::Vector3d(-1.5, 2, 3);
  obs.bb_max = Eigen::Vector3d(4, 5.25, 6);
  obs.res = 0.4;
  const std::string path = JoinPath(dir, "ObsMask7_10.mat");
  WriteDtuObsMask(path, obs);
  const DtuObsMask back = ReadDtuObsMask(path);
  EXPECT_EQ(back.dims, obs.dims);
  EXPECT_EQ(back.mask, obs.mask);
  EXPECT_EQ(back.bb_min, obs.bb_min);
  EXPECT_EQ(back.bb_max, obs.bb_max);
  EXPECT_EQ(back.res, obs.res);
  // Column-major voxel order: element i + d0 * (j + d1 * k).
  EXPECT_EQ(back.At(1, 2, 1), obs.mask[1 + 4 * (2 + 3 * 1)] != 0);
  EXPECT_FALSE(back.At(4, 0, 0));
  EXPECT_FALSE(back.At(-1, 0, 0));

  MatWriteVariable p;
  p.name = "P";
  p.dims = {1, 4};
  p.data = {1, 2, 3, 4};
  WriteMatFile(JoinPath(dir, "plane_raw.mat"), {p}, /*compress=*/false);
  EXPECT_EQ(ReadDtuPlane(JoinPath(dir, "plane_raw.mat")), Eigen::Vector4d(1, 2, 3, 4));
}

// Writes a MAT v5 file holding one double variable `name` directly with libmatio.
void WriteRawMat(const std::string& path, const char* name, std::vector<size_t> dims, std::vector<double> data) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  ASSERT_NE(mat, nullptr);
  matvar_t* var = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, static_cast<int>(dims.size()), dims.data(),
                                data.data(), 0);
  ASSERT_NE(var, nullptr);
  EXPECT_EQ(Mat_VarWrite(mat, var, MAT_COMPRESSION_ZLIB), 0);
  Mat_VarFree(var);
  Mat_Close(mat);
}

TEST(MatReader, BadFilesGiveClearErrors) {
  const std::string dir = testing::CreateTestDir("dtu_mat_bad");
  const std::string missing = JoinPath(dir, "ObsMask9_10.mat");
  testing::ExpectDataErrorMentioning([&] { ReadDtuObsMask(missing); }, {missing, "does not exist"});

  const std::string other = JoinPath(dir, "other.mat");
  WriteRawMat(other, "Foo", {2, 2}, {1, 2, 3, 4});
  testing::ExpectDataErrorMentioning([&] { ReadDtuObsMask(other); }, {other, "missing variable 'ObsMask'", "Foo"});
  testing::ExpectDataErrorMentioning([&] { ReadDtuPlane(other); }, {other, "missing variable 'P'"});

  const std::string bad_plane = JoinPath(dir, "bad_plane.mat");
  WriteRawMat(bad_plane, "P", {3, 1}, {1, 2, 3});
  testing::ExpectDataErrorMentioning([&] { ReadDtuPlane(bad_plane); }, {bad_plane, "4x1"});
  const std::string nan_plane = JoinPath(dir, "nan_plane.mat");
  WriteRawMat(nan_plane, "P", {4, 1}, {1, 2, std::nan(""), 3});
  testing::ExpectDataErrorMentioning([&] { ReadDtuPlane(nan_plane); }, {nan_plane, "non-finite"});

  const std::string not_mat = JoinPath(dir, "not_a_mat.mat");
  WriteFileAtomically(not_mat, [](std::ostream& out) { out << "this is not a MAT file at all"; });
  testing::ExpectDataErrorMentioning([&] { ReadDtuObsMask(not_mat); }, {not_mat, "MAT"});

  std::istringstream stream("garbage");
  testing::ExpectDataErrorMentioning([&] { ReadDtuPlane(stream, "my-stream"); }, {"my-stream"});
}

// ---------------------------------------------------------------------------------------------
// Bad prediction input

TEST(DtuEval, BadPredictionsGiveClearErrors) {
  const std::string dir = testing::CreateTestDir("dtu_bad_pred");
  const DtuGroundTruth gt = PlaneGroundTruth();
  const DtuEvalOptions options;
  const std::string missing = JoinPath(dir, "none.ply");
  testing::ExpectDataErrorMentioning([&] { ReadDtuPrediction(missing, options); }, {missing});

  const std::string empty = JoinPath(dir, "empty.ply");
  WriteFileAtomically(empty, [](std::ostream& out) {
    out << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  });
  testing::ExpectDataErrorMentioning([&] { ReadDtuPrediction(empty, options); }, {empty});

  const std::string nan_cloud = JoinPath(dir, "nan.ply");
  WriteFileAtomically(nan_cloud, [](std::ostream& out) {
    out << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
           "end_header\n1 2 3\nnan 0 0\n";
  });
  testing::ExpectDataErrorMentioning([&] { ReadDtuPrediction(nan_cloud, options); }, {nan_cloud});

  // The library entry point validates too.
  testing::ExpectDataErrorMentioning([&] { EvaluateDtuPoints({}, gt, options, "empty-source"); }, {"empty-source", "no points"});
  testing::ExpectDataErrorMentioning([&] { EvaluateDtuPoints({{1, 2, std::numeric_limits<double>::infinity()}}, gt, options, "inf-source"); },
                  {"inf-source", "non-finite"});
  // A cloud far from the scan: nothing in the mask.
  testing::ExpectDataErrorMentioning([&] { EvaluateDtuPoints(Grid(2, 0.5, 500), gt, options, "far-source"); },
                  {"far-source", "observation mask"});
}

// ---------------------------------------------------------------------------------------------
// Multi-scan runs

TEST(DtuEvalRun, FailingScanIsReportedAndTheOthersScored) {
  const std::string root = testing::CreateTestDir("dtu_run");
  const std::string gt_dir = JoinPath(root, "gt");
  const std::string pred_dir = JoinPath(root, "pred");
  const std::string out_dir = JoinPath(root, "out");
  CreateDirs(pred_dir);
  for (int scan : {1, 4, 9, 10}) WriteGroundTruth(gt_dir, PlaneGroundTruth(scan));
  std::remove(DtuPlanePath(gt_dir, 10).c_str());  // scan 10: ground truth incomplete
  WriteCloud(JoinPath(pred_dir, "igev001_l3.ply"), Grid(20, 0.5, 1.0));
  WriteCloud(JoinPath(pred_dir, "igev004_l3.ply"), Grid(20, 0.5, 2.0));
  WriteFileAtomically(JoinPath(pred_dir, "igev009_l3.ply"), [](std::ostream& out) { out << "ply\ngarbage"; });
  WriteCloud(JoinPath(pred_dir, "igev010_l3.ply"), Grid(20, 0.5, 1.0));

  DtuEvalRunOptions options;
  options.gt_dir = gt_dir;
  options.pred_dir = pred_dir;
  options.method = "igev";
  options.scans = {1, 4, 9, 10, 11};  // scan 11: nothing at all
  options.out_dir = out_dir;
  const DtuEvalReport report = RunDtuEval(options);
  ASSERT_EQ(report.scans.size(), 5u);
  EXPECT_EQ(report.num_ok, 2);
  EXPECT_EQ(report.num_failed, 3);
  EXPECT_TRUE(report.scans[0].ok);
  EXPECT_TRUE(report.scans[1].ok);
  EXPECT_NEAR(report.scans[0].metrics.accuracy, 1.0, 1e-12);
  EXPECT_NEAR(report.scans[1].metrics.completeness, 2.0, 1e-12);
  EXPECT_FALSE(report.scans[2].ok);
  EXPECT_NE(report.scans[2].error.find("igev009_l3.ply"), std::string::npos) << report.scans[2].error;
  EXPECT_FALSE(report.scans[3].ok);
  EXPECT_NE(report.scans[3].error.find("Plane10.mat"), std::string::npos) << report.scans[3].error;
  EXPECT_FALSE(report.scans[4].ok);
  EXPECT_NE(report.scans[4].error.find("ObsMask11_10.mat"), std::string::npos) << report.scans[4].error;
  EXPECT_NEAR(report.accuracy, 1.5, 1e-12);
  EXPECT_NEAR(report.completeness, 1.5, 1e-12);
  EXPECT_NEAR(report.overall, 1.5, 1e-12);

  // Outputs: tables and the error clouds of the scored scans.
  const nlohmann::json j = nlohmann::json::parse(ReadFileText(JoinPath(out_dir, "dtu_eval.json")));
  EXPECT_EQ(j["scans"].size(), 5u);
  EXPECT_EQ(j["scans"][2]["status"], "failed");
  EXPECT_EQ(j["scans"][1]["counts"]["n_in_obs"], 41 * 41);
  EXPECT_NEAR(j["mean"]["overall"].get<double>(), 1.5, 1e-9);
  EXPECT_EQ(j["mean"]["num_failed"], 3);
  const std::string csv = ReadFileText(JoinPath(out_dir, "dtu_eval.csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 5 + 1);
  EXPECT_NE(csv.find("9,failed"), std::string::npos);
  const std::string md = ReadFileText(JoinPath(out_dir, "dtu_eval.md"));
  EXPECT_NE(md.find("| **mean** | **1.5000**"), std::string::npos) << md;
  const io::PointCloud d2s = io::ReadPointCloudPly(JoinPath(out_dir, "vis_004_d2s.ply"));
  ASSERT_EQ(d2s.size(), 41u * 41u);
  ASSERT_TRUE(d2s.HasColors());
  // Distance 2 with threshold 10: alpha 0.2 -> (255, 204, 204).
  EXPECT_EQ(d2s.colors[0], (std::array<uint8_t, 3>{255, 204, 204}));
  const io::PointCloud s2d = io::ReadPointCloudPly(JoinPath(out_dir, "vis_004_s2d.ply"));
  EXPECT_EQ(s2d.size(), 41u * 41u);
  EXPECT_FALSE(FileExists(JoinPath(out_dir, "vis_009_d2s.ply")));

  // Optionally a missing plane means "every STL point counts" (P = (0, 0, 0, 1)).
  options.allow_missing_plane = true;
  options.scans = {10};
  options.out_dir.clear();
  const DtuEvalReport patched = RunDtuEval(options);
  ASSERT_TRUE(patched.scans[0].ok) << patched.scans[0].error;
  EXPECT_EQ(patched.scans[0].metrics.n_gt_above, 41u * 41u);
  EXPECT_NEAR(patched.overall, 1.0, 1e-12);
}

TEST(DtuEvalRun, SingleFileAndPatterns) {
  IGEV_SHARED_OR_SKIP(dir, "fixtures/dtu_eval");
  DtuEvalRunOptions options;
  options.gt_dir = dir;
  options.pred_file = JoinPath(dir, "cloud_fused.ply");
  options.scans = {1};
  options.write_error_clouds = false;
  const DtuEvalReport report = RunDtuEval(options);
  ASSERT_EQ(report.num_ok, 1);
  EXPECT_NEAR(report.overall, report.scans[0].metrics.overall, 0);
  EXPECT_EQ(report.scans[0].metrics.n_in_obs, 4348u);

  EXPECT_EQ(FormatScanPattern("scan%d/fused.ply", 4), "scan4/fused.ply");
  EXPECT_EQ(FormatScanPattern("m%03d_l3.ply", 4), "m004_l3.ply");
  EXPECT_EQ(FormatScanPattern("100%%_%2d.ply", 7), "100%_ 7.ply");
  EXPECT_THROW(FormatScanPattern("scan.ply", 1), Error);
  EXPECT_THROW(FormatScanPattern("%d_%d.ply", 1), Error);
  EXPECT_THROW(FormatScanPattern("%s.ply", 1), Error);
  options.pred_file.clear();
  options.pred_dir = "/preds";
  options.method = "igev";
  EXPECT_EQ(DtuPredictionPath(options, 23), "/preds/igev023_l3.ply");
  options.pattern = "scan%d.ply";
  EXPECT_EQ(DtuPredictionPath(options, 23), "/preds/scan23.ply");
  // Inconsistent options are caller errors.
  options.pred_file = "x.ply";
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace igev::eval
