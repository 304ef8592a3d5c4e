// Point clouds and triangle meshes as plain structures of arrays, and their PLY I/O.
// Reads binary (either endianness) and ASCII PLY, any numeric property types (colours as uchar, or
// float in [0, 1]), polygon faces fan-triangulated; writes float32 x y z [nx ny nz] [uchar red green
// blue] (+ face list uchar int vertex_indices), the layout of COLMAP's fused.ply. See io/ply_format.h.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace igev::io {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;              // empty or one per point
  std::vector<std::array<uint8_t, 3>> colors;        // empty or one per point (RGB)

  size_t size() const { return points.size(); }
  bool HasNormals() const { return !normals.empty() && normals.size() == points.size(); }
  bool HasColors() const { return !colors.empty() && colors.size() == points.size(); }
};

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> vertex_normals;       // empty or one per vertex
  std::vector<std::array<uint8_t, 3>> vertex_colors; // empty or one per vertex
  std::vector<Eigen::Vector3i> triangles;
};

// PLY (binary little-endian or ASCII). Readers throw DataError on a missing/unreadable file, a file
// without vertices, or non-finite coordinates. Writers are atomic.
PointCloud ReadPointCloudPly(const std::string& path);
PointCloud ReadPointCloudPly(std::istream& in, const std::string& source);
void WritePointCloudPly(const std::string& path, const PointCloud& cloud, bool binary = true);
void WritePointCloudPly(std::ostream& out, const PointCloud& cloud, bool binary = true);

TriangleMesh ReadTriangleMeshPly(const std::string& path);
TriangleMesh ReadTriangleMeshPly(std::istream& in, const std::string& source);
void WriteTriangleMeshPly(const std::string& path, const TriangleMesh& mesh, bool binary = true);
void WriteTriangleMeshPly(std::ostream& out, const TriangleMesh& mesh, bool binary = true);
// Wavefront OBJ (vertices, optional vertex colours as "v x y z r g b", faces).
void WriteTriangleMeshObj(const std::string& path, const TriangleMesh& mesh);

}  // namespace igev::io
