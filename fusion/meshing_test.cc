#include "fusion/meshing.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <utility>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "tests/testing.h"

namespace igev::fusion {
namespace {

// Fibonacci sampling of a sphere of radius r at centre c, outward normals, colour from height.
io::PointCloud Sphere(int n, double r, const Eigen::Vector3f& c, bool normals) {
  io::PointCloud cloud;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double rho = std::sqrt(1.0 - z * z);
    const Eigen::Vector3f u(static_cast<float>(rho * std::cos(golden * i)), static_cast<float>(rho * std::sin(golden * i)),
                            static_cast<float>(z));
    cloud.points.push_back(c + static_cast<float>(r) * u);
    if (normals) cloud.normals.push_back(u);
    const uint8_t g = static_cast<uint8_t>(127.5 * (z + 1));
    cloud.colors.push_back({g, 100, static_cast<uint8_t>(255 - g)});
  }
  return cloud;
}

// Edges used by exactly one triangle (0 for a closed surface).
size_t BoundaryEdges(const io::TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> count;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      int a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      ++count[{a, b}];
    }
  }
  size_t boundary = 0;
  for (const auto& [edge, n] : count) boundary += n == 1;
  return boundary;
}

double SurfaceArea(const io::TriangleMesh& mesh) {
  double area = 0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
                          c = mesh.vertices[t[2]].cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

void ExpectNearSphere(const io::TriangleMesh& mesh, double r, const Eigen::Vector3f& c, double max_err,
                      double mean_err) {
  ASSERT_FALSE(mesh.vertices.empty());
  double sum = 0, worst = 0;
  for (const Eigen::Vector3f& v : mesh.vertices) {
    const double e = std::abs((v - c).norm() - r);
    sum += e;
    worst = std::max(worst, e);
  }
  EXPECT_LT(worst, max_err * r);
  EXPECT_LT(sum / mesh.vertices.size(), mean_err * r);
}

TEST(Meshing, SampledSphereGivesAClosedMeshOnTheSphere) {
  const Eigen::Vector3f c(1, -2, 5);
  const double r = 2.0;
  MeshingOptions options;
  options.depth = 7;
  options.density_quantile = 0;  // no trimming: Poisson's surface is closed
  MeshingStats stats;
  const io::TriangleMesh mesh = MeshPointCloud(Sphere(6000, r, c, true), options, &stats);
  EXPECT_EQ(stats.input_points, 6000u);
  EXPECT_GT(mesh.triangles.size(), 1000u);
  EXPECT_EQ(BoundaryEdges(mesh), 0u);
  ExpectNearSphere(mesh, r, c, 0.03, 0.01);
  EXPECT_NEAR(SurfaceArea(mesh), 4 * M_PI * r * r, 0.05 * 4 * M_PI * r * r);
  ASSERT_EQ(mesh.vertex_colors.size(), mesh.vertices.size());
  ASSERT_EQ(mesh.vertex_normals.size(), mesh.vertices.size());
  // Colours are interpolated from the samples: blue-ish at the bottom, red-ish at the top.
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const float h = (mesh.vertices[i].z() - c.z()) / r;
    if (h > 0.9f) {
      EXPECT_GT(mesh.vertex_colors[i][0], 200);
    }
    if (h < -0.9f) {
      EXPECT_LT(mesh.vertex_colors[i][0], 55);
    }
  }
}

TEST(Meshing, DensityTrimmingRemovesTheUnsupportedPart) {
  // A hemisphere: Poisson closes it with a low-density cap that trimming must remove.
  io::PointCloud half;
  const io::PointCloud full = Sphere(8000, 1.0, Eigen::Vector3f::Zero(), true);
  for (size_t i = 0; i < full.size(); ++i) {
    if (full.points[i].z() > 0) {
      half.points.push_back(full.points[i]);
      half.normals.push_back(full.normals[i]);
      half.colors.push_back(full.colors[i]);
    }
  }
  MeshingOptions options;
  options.depth = 7;
  options.bounds_margin = -1;
  options.density_quantile = 0;
  const io::TriangleMesh untrimmed = MeshPointCloud(half, options);
  options.density_quantile = 0.3;
  MeshingStats stats;
  const io::TriangleMesh trimmed = MeshPointCloud(half, options, &stats);
  EXPECT_LT(trimmed.vertices.size(), untrimmed.vertices.size());
  EXPECT_GT(stats.density_threshold, 0);
  size_t below_untrimmed = 0, below_trimmed = 0;
  for (const auto& v : untrimmed.vertices) below_untrimmed += v.z() < -0.2f;
  for (const auto& v : trimmed.vertices) below_trimmed += v.z() < -0.2f;
  EXPECT_GT(below_untrimmed, 0u);
  EXPECT_LT(below_trimmed, below_untrimmed / 4 + 1);
  // What remains is on the sampled hemisphere.
  size_t near = 0;
  for (const auto& v : trimmed.vertices) near += std::abs(v.norm() - 1.0f) < 0.05f;
  EXPECT_GT(near, trimmed.vertices.size() * 9 / 10);
}

TEST(Meshing, FarOutliersDoNotSwallowTheResolution) {
  io::PointCloud cloud = Sphere(6000, 1.0, Eigen::Vector3f::Zero(), true);
  for (int k = 0; k < 10; ++k) {  // fused "horizon" points
    cloud.points.emplace_back(1e9f * (k + 1), -5e8f, 3e9f);
    cloud.normals.emplace_back(0, 0, 1);
    cloud.colors.push_back({0, 0, 0});
  }
  MeshingOptions options;
  options.depth = 7;
  options.density_quantile = 0;
  MeshingStats stats;
  const io::TriangleMesh mesh = MeshPointCloud(cloud, options, &stats);
  EXPECT_EQ(stats.points_used, 6000u);
  EXPECT_GT(mesh.triangles.size(), 1000u);
  ExpectNearSphere(mesh, 1.0, Eigen::Vector3f::Zero(), 0.03, 0.01);
}

TEST(Meshing, EstimatesNormalsWhenMissing) {
  MeshingOptions options;
  options.depth = 6;
  options.density_quantile = 0.01;
  const io::TriangleMesh mesh = MeshPointCloud(Sphere(3000, 1.0, Eigen::Vector3f::Zero(), false), options);
  ExpectNearSphere(mesh, 1.0, Eigen::Vector3f::Zero(), 0.06, 0.02);
}

// Tiles: the sphere split into at least 4 tiles gives a mesh on the sphere, within about a cell of
// the one-piece mesh, and the largest solve holds far fewer points than the cloud.
TEST(Meshing, TiledMeshMatchesTheOnePieceMesh) {
  const double r = 1.0;
  const Eigen::Vector3f c(0.5f, -0.25f, 2.0f);
  const io::PointCloud cloud = Sphere(12000, r, c, true);
  MeshingOptions options;
  options.depth = 7;
  // On a uniformly sampled sphere the density quantile trims arbitrary patches, differently per
  // solve; without it the two meshes must cover the same surface.
  options.density_quantile = 0;
  MeshingStats one_stats, tiled_stats;
  const io::TriangleMesh one = MeshPointCloud(cloud, options, &one_stats);
  options.tile_points = 3000;
  const io::TriangleMesh tiled = MeshPointCloud(cloud, options, &tiled_stats);
  EXPECT_EQ(one_stats.tiles, 1);
  EXPECT_GE(tiled_stats.tiles, 4);
  EXPECT_LT(tiled_stats.largest_tile_points, cloud.size() * 3 / 4);
  const double cell = 2 * r * 1.1 / 128;  // the one-piece cube / 2^depth (the sphere's bounds are 2r wide)
  ExpectNearSphere(tiled, r, c, 0.03, 0.01);
  // Each tiled vertex lies within 2 cells of a one-piece vertex, and the two cover the same area.
  size_t far = 0;
  for (const Eigen::Vector3f& v : tiled.vertices) {
    float best = std::numeric_limits<float>::max();
    for (const Eigen::Vector3f& w : one.vertices) best = std::min(best, (v - w).squaredNorm());
    far += std::sqrt(best) > 2 * cell;
  }
  EXPECT_LT(far, tiled.vertices.size() / 100) << far << " of " << tiled.vertices.size() << " vertices are far";
  EXPECT_NEAR(static_cast<double>(tiled.triangles.size()), static_cast<double>(one.triangles.size()),
              0.1 * one.triangles.size());
}

TEST(Meshing, RunMeshingWritesPlyAndObj) {
  const std::string dir = testing::CreateTestDir("meshing_run");
  io::WritePointCloudPly(dir + "/cloud.ply", Sphere(3000, 1.0, Eigen::Vector3f::Zero(), true));
  MeshingOptions options;
  options.depth = 6;
  const MeshingStats stats = RunMeshing(dir + "/cloud.ply", dir + "/mesh.ply", dir + "/mesh.obj", options);
  const io::TriangleMesh mesh = io::ReadTriangleMeshPly(dir + "/mesh.ply");
  EXPECT_EQ(mesh.triangles.size(), stats.triangles);
  EXPECT_EQ(mesh.vertices.size(), stats.vertices);
  const std::string obj = ReadFileText(dir + "/mesh.obj");
  EXPECT_NE(obj.find("\nf "), std::string::npos);
  EXPECT_THROW(RunMeshing(dir + "/missing.ply", dir + "/x.ply", "", options), DataError);
  EXPECT_FALSE(FileExists(dir + "/x.ply"));
}

TEST(Meshing, RejectsEmptyCloudAndBadOptions) {
  EXPECT_THROW(MeshPointCloud(io::PointCloud(), MeshingOptions()), Error);
  MeshingOptions options;
  options.density_quantile = 1.0;
  EXPECT_THROW(options.Check(), Error);
  options = MeshingOptions();
  options.depth = 0;
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace igev::fusion
