#include "io/point_cloud.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "open3d/geometry/PointCloud.h"
#include "open3d/geometry/TriangleMesh.h"
#include "open3d/io/PointCloudIO.h"
#include "open3d/io/TriangleMeshIO.h"
#include "tests/testing.h"

namespace igev::io {
namespace {

using igev::testing::ExpectDataError;

PointCloud RandomCloud(size_t n, bool normals, bool colors, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-500, 500);
  PointCloud cloud;
  for (size_t i = 0; i < n; ++i) {
    cloud.points.emplace_back(u(rng), u(rng), u(rng));
    if (normals) cloud.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
    if (colors) cloud.colors.push_back({uint8_t(rng()), uint8_t(rng()), uint8_t(rng())});
  }
  return cloud;
}

void ExpectSameCloud(const PointCloud& a, const PointCloud& b, float tol) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.HasNormals(), b.HasNormals());
  ASSERT_EQ(a.HasColors(), b.HasColors());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_LE((a.points[i] - b.points[i]).cwiseAbs().maxCoeff(), tol * (1 + a.points[i].cwiseAbs().maxCoeff()))
        << i;
    if (a.HasNormals()) {
      ASSERT_LE((a.normals[i] - b.normals[i]).cwiseAbs().maxCoeff(), tol) << i;
    }
    if (a.HasColors()) {
      ASSERT_EQ(a.colors[i], b.colors[i]) << i;
    }
  }
}

std::string WriteText(const std::string& dir, const std::string& name, const std::string& content) {
  const std::string path = JoinPath(dir, name);
  std::ofstream out(path, std::ios::binary);
  out << content;
  return path;
}

class PointCloudRoundTrip : public ::testing::TestWithParam<std::tuple<bool, bool, bool>> {};

TEST_P(PointCloudRoundTrip, PathAndStream) {
  const auto [binary, normals, colors] = GetParam();
  const PointCloud cloud = RandomCloud(257, normals, colors, 11);
  const std::string dir = testing::CreateTestDir("ply_roundtrip");
  const std::string path = JoinPath(dir, "cloud.ply");
  WritePointCloudPly(path, cloud, binary);
  // Both are exact: binary stores float32, ASCII the shortest decimal that reads back to the float.
  const float tol = 0.0f;
  ExpectSameCloud(cloud, ReadPointCloudPly(path), tol);
  std::stringstream buffer;
  WritePointCloudPly(buffer, cloud, binary);
  ExpectSameCloud(cloud, ReadPointCloudPly(buffer, "buffer"), tol);
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1u);
}

INSTANTIATE_TEST_SUITE_P(AllLayouts, PointCloudRoundTrip,
                         ::testing::Combine(::testing::Bool(), ::testing::Bool(), ::testing::Bool()));

TEST(PointCloudPly, ReadsFusionFixture) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/dtu_eval/cloud_fused.ply");
  const PointCloud cloud = ReadPointCloudPly(path);
  ASSERT_EQ(cloud.size(), 40928u);
  EXPECT_TRUE(cloud.HasColors());
  EXPECT_FALSE(cloud.HasNormals());
  // Independent decoding of the first and last vertex (header, then 15-byte records).
  const std::string bytes = ReadFileText(path);
  const size_t data = bytes.find("end_header\n") + std::strlen("end_header\n");
  ASSERT_EQ(bytes.size() - data, 40928u * 15);
  for (size_t i : {size_t(0), size_t(40927)}) {
    float xyz[3];
    std::memcpy(xyz, bytes.data() + data + i * 15, 12);
    EXPECT_EQ(cloud.points[i], Eigen::Vector3f(xyz[0], xyz[1], xyz[2])) << i;
    EXPECT_EQ(cloud.colors[i][0], static_cast<uint8_t>(bytes[data + i * 15 + 12])) << i;
    EXPECT_EQ(cloud.colors[i][2], static_cast<uint8_t>(bytes[data + i * 15 + 14])) << i;
  }
  IGEV_SHARED_OR_SKIP(ref, "fixtures/fusion_dtu_layout/fused_reference.ply");
  EXPECT_EQ(ReadPointCloudPly(ref).size(), 40928u);
}

TEST(PointCloudPly, WritesFloat32LikeColmapFusedPly) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/dtu_eval/cloud_fused.ply");
  const PointCloud cloud = ReadPointCloudPly(path);
  std::stringstream buffer;
  WritePointCloudPly(buffer, cloud, true);
  const std::string ours = buffer.str(), theirs = ReadFileText(path);
  EXPECT_NE(ours.find("property float x\n"), std::string::npos);
  EXPECT_NE(ours.find("property uchar red\n"), std::string::npos);
  const std::string end = "end_header\n";
  // Same record layout, so the data sections are byte-identical.
  EXPECT_EQ(ours.substr(ours.find(end) + end.size()), theirs.substr(theirs.find(end) + end.size()));
}

std::string Bytes(const void* data, size_t size) { return std::string(static_cast<const char*>(data), size); }

template <typename T>
std::string BigEndian(T value) {
  std::string b = Bytes(&value, sizeof(T));
  std::reverse(b.begin(), b.end());
  return b;
}

TEST(PointCloudPly, ReadsBigEndianDoublesAndSkipsUnknownData) {
  // Big-endian, double coordinates, an extra int property, float colours in [0, 1], a list property
  // inside the vertex record and an unknown element after the vertices.
  std::string ply =
      "ply\nformat binary_big_endian 1.0\ncomment test\nelement vertex 2\nproperty double x\n"
      "property int label\nproperty double y\nproperty double z\nproperty float red\nproperty float green\n"
      "property float blue\nproperty list uchar short extra\nelement edge 1\nproperty int vertex1\n"
      "property int vertex2\nend_header\n";
  const double xyz[2][3] = {{1.5, -2.25, 1e3}, {0.1, 0.2, 0.3}};
  for (int i = 0; i < 2; ++i) {
    ply += BigEndian(xyz[i][0]) + BigEndian(int32_t{7}) + BigEndian(xyz[i][1]) + BigEndian(xyz[i][2]);
    ply += BigEndian(1.0f) + BigEndian(0.0f) + BigEndian(0.5f);
    ply += std::string(1, static_cast<char>(i)) + std::string(2 * i, '\x01');  // list of i shorts
  }
  ply += BigEndian(int32_t{0}) + BigEndian(int32_t{1});
  std::istringstream in(ply);
  const PointCloud cloud = ReadPointCloudPly(in, "big.ply");
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(1.5f, -2.25f, 1000.0f));
  EXPECT_EQ(cloud.points[1], Eigen::Vector3d(0.1, 0.2, 0.3).cast<float>());
  ASSERT_TRUE(cloud.HasColors());
  EXPECT_EQ(cloud.colors[1], (std::array<uint8_t, 3>{255, 0, 128}));
  EXPECT_FALSE(cloud.HasNormals());
}

TEST(TriangleMeshPly, QuadsAreFanTriangulated) {
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n";
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  ply += Bytes(v, sizeof(v));
  const uint32_t quad[4] = {0, 1, 2, 3};
  ply += std::string(1, '\x04') + Bytes(quad, sizeof(quad));
  std::istringstream in(ply);
  const TriangleMesh mesh = ReadTriangleMeshPly(in, "quad.ply");
  ASSERT_EQ(mesh.triangles.size(), 2u);
  EXPECT_EQ(mesh.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(0, 2, 3));
}

TEST(PointCloudPly, ReadsAsciiWithOtherPropertyTypes) {
  const std::string dir = testing::CreateTestDir("ply_ascii");
  const std::string path = WriteText(dir, "a.ply",
                                     "ply\nformat ascii 1.0\ncomment hand written\nelement vertex 2\n"
                                     "property double x\nproperty double y\nproperty double z\n"
                                     "property float confidence\n"
                                     "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                                     "end_header\n1.5 2 3 0.9 255 0 7\n-4 5e2 6.25 0.1 1 2 3\n");
  const PointCloud cloud = ReadPointCloudPly(path);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(-4, 500, 6.25));
  ASSERT_TRUE(cloud.HasColors());
  EXPECT_EQ(cloud.colors[0], (std::array<uint8_t, 3>{255, 0, 7}));
}

TEST(PointCloudPly, BadInput) {
  const std::string dir = testing::CreateTestDir("ply_bad");
  ExpectDataError([&] { ReadPointCloudPly(JoinPath(dir, "missing.ply")); }, "missing.ply");
  ExpectDataError([&] { ReadPointCloudPly(WriteText(dir, "garbage.ply", "not a ply file\n")); }, "garbage.ply");
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n";
  ExpectDataError([&] { ReadPointCloudPly(WriteText(dir, "truncated.ply", header + std::string(40, '\0'))); },
                  "truncated.ply");
  ExpectDataError(
      [&] {
        ReadPointCloudPly(WriteText(dir, "empty.ply",
                                    "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                                    "property float z\nend_header\n"));
      },
      "empty.ply");
  ExpectDataError(
      [&] {
        ReadPointCloudPly(WriteText(dir, "nan.ply",
                                    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                                    "property float z\nend_header\n1 2 3\nnan 0 0\n"));
      },
      "non-finite");
  std::istringstream garbage("ply\nformat what 1.0\n");
  ExpectDataError([&] { ReadPointCloudPly(garbage, "stream.ply"); }, "stream.ply: PLY header line 2");
  std::istringstream no_end("ply\nformat ascii 1.0\nelement vertex 1\n");
  ExpectDataError([&] { ReadPointCloudPly(no_end, "s.ply"); }, "end_header");
  // A huge vertex count in a tiny file is rejected before allocating.
  std::istringstream huge(
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n0123456789ab");
  ExpectDataError([&] { ReadPointCloudPly(huge, "huge.ply"); }, "declares 4000000000000 records");
  std::istringstream no_xyz(
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "end_header\n01234567");
  ExpectDataError([&] { ReadPointCloudPly(no_xyz, "noz.ply"); }, "lacks x, y or z");
  std::string inf_ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n";
  const float inf_xyz[3] = {1, std::numeric_limits<float>::infinity(), 0};
  inf_ply.append(reinterpret_cast<const char*>(inf_xyz), sizeof(inf_xyz));
  std::istringstream inf_in(inf_ply);
  ExpectDataError([&] { ReadPointCloudPly(inf_in, "inf.ply"); }, "non-finite");
  // Header duplicates (found by fuzzing: a second vertex element with other properties left
  // normals for 4 points on a cloud of 2).
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  std::istringstream two_elements("ply\nformat ascii 1.0\nelement vertex 1\n" + xyz +
                                  "property float nx\nelement vertex 1\n" + xyz + "end_header\n0 0 0 1\n0 0 0\n");
  ExpectDataError([&] { ReadPointCloudPly(two_elements, "dup.ply"); }, "element 'vertex' declared twice");
  std::istringstream two_formats("ply\nformat ascii 1.0\nformat binary_big_endian 1.0\nelement vertex 1\n" + xyz +
                                 "end_header\n0 0 0\n");
  ExpectDataError([&] { ReadPointCloudPly(two_formats, "dup.ply"); }, "second 'format' line");
  std::istringstream two_x("ply\nformat ascii 1.0\nelement vertex 1\n" + xyz + "property float x\nend_header\n0 0 0 0\n");
  ExpectDataError([&] { ReadPointCloudPly(two_x, "dup.ply"); }, "property 'x' declared twice");
  // Attribute arrays of the wrong length are a caller error.
  PointCloud bad = RandomCloud(3, false, false, 1);
  bad.colors.resize(2);
  EXPECT_THROW(WritePointCloudPly(JoinPath(dir, "bad.ply"), bad), Error);
}

TriangleMesh Tetrahedron(bool normals, bool colors) {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  if (normals) {
    for (const auto& v : mesh.vertices) mesh.vertex_normals.push_back((v - Eigen::Vector3f(0.25f, 0.25f, 0.25f)).normalized());
  }
  if (colors) mesh.vertex_colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {10, 20, 30}};
  return mesh;
}

TEST(TriangleMeshPly, RoundTrip) {
  const std::string dir = testing::CreateTestDir("mesh");
  for (bool binary : {true, false}) {
    for (bool attributes : {true, false}) {
      const TriangleMesh mesh = Tetrahedron(attributes, attributes);
      const std::string path = JoinPath(dir, "mesh.ply");
      WriteTriangleMeshPly(path, mesh, binary);
      std::stringstream buffer;
      WriteTriangleMeshPly(buffer, mesh, binary);
      for (const TriangleMesh& back : {ReadTriangleMeshPly(path), ReadTriangleMeshPly(buffer, "buffer")}) {
        ASSERT_EQ(back.vertices.size(), 4u);
        ASSERT_EQ(back.triangles.size(), 4u);
        for (size_t i = 0; i < 4; ++i) {
          EXPECT_LE((back.vertices[i] - mesh.vertices[i]).norm(), 1e-6f);
          EXPECT_EQ(back.triangles[i], mesh.triangles[i]);
        }
        EXPECT_EQ(back.vertex_normals.size(), mesh.vertex_normals.size());
        EXPECT_EQ(back.vertex_colors, mesh.vertex_colors);
      }
    }
  }
}

TEST(TriangleMeshPly, BadInput) {
  const std::string dir = testing::CreateTestDir("mesh_bad");
  ExpectDataError(
      [&] {
        ReadTriangleMeshPly(WriteText(dir, "badface.ply",
                                      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"));
      },
      "badface.ply");
  ExpectDataError([&] { ReadTriangleMeshPly(JoinPath(dir, "none.ply")); }, "none.ply");
  // Malformed ASCII face lists (Open3D 0.16 crashes on these).
  const std::string ascii_header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  for (const auto& [face, needle] : std::vector<std::pair<std::string, std::string>>{
           {"2 0 1\n", "has 2 vertices"},
           {"4 0 1 2\n", "truncated"},
           {"3 0 1 -2\n", "invalid vertex index"},
           {"3 0 1 1.5\n", "invalid vertex index"},
           {"99999999 0\n", "invalid list length"},
           {"3 0 1 x\n", "bad number 'x'"}}) {
    std::istringstream in(ascii_header + face);
    ExpectDataError([&] { ReadTriangleMeshPly(in, "ascii.ply"); }, needle);
  }
  // The same bad index in a binary file, and a binary face list cut short.
  TriangleMesh mesh = Tetrahedron(false, false);
  std::stringstream good;
  WriteTriangleMeshPly(good, mesh, true);
  std::string bytes = good.str();
  bytes[bytes.size() - 4] = 9;  // last index of the last face -> vertex 9 of 4
  std::istringstream bad_index(bytes);
  ExpectDataError([&] { ReadTriangleMeshPly(bad_index, "bin.ply"); }, "references vertex 9");
  std::istringstream cut(good.str().substr(0, good.str().size() - 5));
  ExpectDataError([&] { ReadTriangleMeshPly(cut, "cut.ply"); }, "cut.ply: truncated");
  mesh.triangles.push_back({0, 1, 4});
  EXPECT_THROW(WriteTriangleMeshPly(JoinPath(dir, "w.ply"), mesh), Error);
}

TEST(TriangleMeshObj, WritesVerticesColorsAndOneBasedFaces) {
  const std::string dir = testing::CreateTestDir("obj");
  const std::string path = JoinPath(dir, "m.obj");
  WriteTriangleMeshObj(path, Tetrahedron(false, true));
  std::istringstream in(ReadFileText(path));
  std::string line;
  int v = 0, f = 0;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) {
      std::istringstream words(line.substr(2));
      double x, y, z, r, g, b;
      ASSERT_TRUE(words >> x >> y >> z >> r >> g >> b) << line;
      if (v == 1) {
        EXPECT_EQ(x, 1.0);
        EXPECT_EQ(g, 1.0);
        EXPECT_EQ(r, 0.0);
      }
      ++v;
    } else if (line.rfind("f ", 0) == 0) {
      if (f == 0) {
        EXPECT_EQ(line, "f 1 3 2");
      }
      ++f;
    }
  }
  EXPECT_EQ(v, 4);
  EXPECT_EQ(f, 4);
  TriangleMesh bad = Tetrahedron(false, false);
  bad.triangles.push_back({0, 1, 9});
  EXPECT_THROW(WriteTriangleMeshObj(JoinPath(dir, "bad.obj"), bad), Error);
}

// Files cross between Open3D (double coordinates, %g ASCII) and igev_io in both directions.
TEST(PointCloudPly, InteroperatesWithOpen3D) {
  const std::string dir = testing::CreateTestDir("ply_open3d");
  const PointCloud cloud = RandomCloud(500, true, true, 21);
  for (bool binary : {true, false}) {
    // igev_io -> Open3D.
    const std::string ours = JoinPath(dir, binary ? "ours_bin.ply" : "ours_ascii.ply");
    WritePointCloudPly(ours, cloud, binary);
    open3d::geometry::PointCloud o3d;
    ASSERT_TRUE(open3d::io::ReadPointCloud(ours, o3d));
    ASSERT_EQ(o3d.points_.size(), cloud.size());
    ASSERT_TRUE(o3d.HasNormals() && o3d.HasColors());
    for (size_t i = 0; i < cloud.size(); ++i) {
      ASSERT_EQ(o3d.points_[i].cast<float>(), cloud.points[i]) << i;
      ASSERT_EQ(o3d.normals_[i].cast<float>(), cloud.normals[i]) << i;
      ASSERT_NEAR(o3d.colors_[i].x() * 255.0, cloud.colors[i][0], 1e-6) << i;
    }
    // Open3D -> igev_io (double coordinates in binary; 6 significant digits in ASCII).
    const std::string theirs = JoinPath(dir, binary ? "o3d_bin.ply" : "o3d_ascii.ply");
    ASSERT_TRUE(open3d::io::WritePointCloud(theirs, o3d, open3d::io::WritePointCloudOption(!binary)));
    const PointCloud back = ReadPointCloudPly(theirs);
    ASSERT_EQ(back.size(), cloud.size());
    ASSERT_TRUE(back.HasNormals() && back.HasColors());
    for (size_t i = 0; i < cloud.size(); ++i) {
      const float tol = binary ? 0.0f : 1e-5f * (1 + cloud.points[i].cwiseAbs().maxCoeff());
      ASSERT_LE((back.points[i] - cloud.points[i]).cwiseAbs().maxCoeff(), tol) << i;
      ASSERT_EQ(back.colors[i], cloud.colors[i]) << i;
    }
  }
  // Meshes: ours -> Open3D -> ours.
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  mesh.vertex_colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {10, 20, 30}};
  const std::string ours = JoinPath(dir, "mesh.ply");
  WriteTriangleMeshPly(ours, mesh, true);
  open3d::geometry::TriangleMesh o3d;
  ASSERT_TRUE(open3d::io::ReadTriangleMesh(ours, o3d));
  ASSERT_EQ(o3d.triangles_.size(), 4u);
  EXPECT_EQ(o3d.triangles_[3], Eigen::Vector3i(1, 2, 3));
  const std::string theirs = JoinPath(dir, "mesh_o3d.ply");
  ASSERT_TRUE(open3d::io::WriteTriangleMesh(theirs, o3d));
  const TriangleMesh back = ReadTriangleMeshPly(theirs);
  EXPECT_EQ(back.triangles, mesh.triangles);
  EXPECT_EQ(back.vertex_colors, mesh.vertex_colors);
}

// A 2M-point binary cloud (xyz + rgb, 30 MB) reads back whole (the reader's speed is logged: about
// 0.2 s of CPU here, 10M points 1.0 s against Open3D's 3.0 s; no test bounds time).
TEST(PointCloudPly, LargeBinaryCloudReadsBack) {
  const std::string dir = testing::CreateTestDir("ply_large");
  const std::string path = JoinPath(dir, "large.ply");
  const PointCloud cloud = RandomCloud(2000000, false, true, 5);
  WritePointCloudPly(path, cloud, true);
  const std::clock_t start = std::clock();
  const PointCloud back = ReadPointCloudPly(path);
  const double cpu_seconds = static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
  ASSERT_EQ(back.size(), cloud.size());
  EXPECT_EQ(back.points.back(), cloud.points.back());
  EXPECT_EQ(back.colors[12345], cloud.colors[12345]);
  LOG_INFO << "read 2M points in " << cpu_seconds << " s of CPU";
}

}  // namespace
}  // namespace igev::io
