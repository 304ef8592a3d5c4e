#include "io/point_cloud.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "open3d/geometry/PointCloud.h"
#include "open3d/geometry/TriangleMesh.h"
#include "open3d/io/PointCloudIO.h"
#include "open3d/io/TriangleMeshIO.h"

namespace igev::io {
namespace fs = std::filesystem;
namespace {

// A temporary .ply file for the stream overloads (Open3D reads and writes only named files);
// removed when the object goes out of scope.
class TempPly {
 public:
  TempPly() {
    static std::atomic<int> counter{0};
    path_ = (fs::temp_directory_path() /
             ("igev_ply_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".ply"))
                .string();
  }
  ~TempPly() {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void CopyStreamToFile(std::istream& in, const std::string& path, const std::string& source) {
  std::ofstream out(path, std::ios::binary);
  if (!out) THROW_DATA_ERROR(source) << "cannot create temporary file " << path;
  out << in.rdbuf();
  if (in.bad()) THROW_DATA_ERROR(source) << "read error";
  out.flush();
  if (!out) THROW_DATA_ERROR(source) << "cannot write temporary file " << path;
}

void CopyFileToStream(const std::string& path, std::ostream& out) {
  std::ifstream in = OpenInputFile(path);
  out << in.rdbuf();
  if (!out) THROW_DATA_ERROR(path) << "cannot copy into the output stream";
}

uint8_t ToByte(double value) {
  return static_cast<uint8_t>(std::lround(std::clamp(value, 0.0, 1.0) * 255.0));
}

void CheckFinite(const std::vector<Eigen::Vector3f>& points, const std::string& source, const char* what) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      THROW_DATA_ERROR(source) << "non-finite " << what << " at vertex " << i << ": " << points[i].transpose();
    }
  }
}

std::vector<Eigen::Vector3f> ToFloat(const std::vector<Eigen::Vector3d>& in) {
  std::vector<Eigen::Vector3f> out(in.size());
  for (size_t i = 0; i < in.size(); ++i) out[i] = in[i].cast<float>();
  return out;
}

std::vector<Eigen::Vector3d> ToDouble(const std::vector<Eigen::Vector3f>& in) {
  std::vector<Eigen::Vector3d> out(in.size());
  for (size_t i = 0; i < in.size(); ++i) out[i] = in[i].cast<double>();
  return out;
}

std::vector<std::array<uint8_t, 3>> ToBytes(const std::vector<Eigen::Vector3d>& in) {
  std::vector<std::array<uint8_t, 3>> out(in.size());
  for (size_t i = 0; i < in.size(); ++i) out[i] = {ToByte(in[i].x()), ToByte(in[i].y()), ToByte(in[i].z())};
  return out;
}

std::vector<Eigen::Vector3d> ToUnit(const std::vector<std::array<uint8_t, 3>>& in) {
  std::vector<Eigen::Vector3d> out(in.size());
  for (size_t i = 0; i < in.size(); ++i) out[i] = Eigen::Vector3d(in[i][0], in[i][1], in[i][2]) / 255.0;
  return out;
}

void CheckAttributeSizes(size_t vertices, size_t normals, size_t colors, const char* what) {
  THROW_CHECK(normals == 0 || normals == vertices)
      << what << ": " << normals << " normals for " << vertices << " vertices";
  THROW_CHECK(colors == 0 || colors == vertices) << what << ": " << colors << " colors for " << vertices << " vertices";
}

void CheckPlyPath(const std::string& path) {
  if (!FileExists(path)) {
    if (DirExists(path)) THROW_DATA_ERROR(path) << "is a directory, expected a PLY file";
    THROW_DATA_ERROR(path) << "file does not exist";
  }
}

}  // namespace

PointCloud ReadPointCloudPly(const std::string& path) {
  CheckPlyPath(path);
  open3d::geometry::PointCloud o3d;
  open3d::io::ReadPointCloudOption options;
  options.format = "ply";
  if (!open3d::io::ReadPointCloudFromPLY(path, o3d, options)) {
    THROW_DATA_ERROR(path) << "cannot read PLY point cloud (bad header, truncated data or no vertex element)";
  }
  if (o3d.points_.empty()) THROW_DATA_ERROR(path) << "PLY file has no vertices";
  PointCloud cloud;
  cloud.points = ToFloat(o3d.points_);
  CheckFinite(cloud.points, path, "coordinates");
  if (o3d.HasNormals()) cloud.normals = ToFloat(o3d.normals_);
  if (o3d.HasColors()) cloud.colors = ToBytes(o3d.colors_);
  return cloud;
}

PointCloud ReadPointCloudPly(std::istream& in, const std::string& source) {
  TempPly tmp;
  CopyStreamToFile(in, tmp.path(), source);
  try {
    return ReadPointCloudPly(tmp.path());
  } catch (const DataError& e) {
    // Name the caller's source, not the temporary file.
    THROW_DATA_ERROR(source) << e.what() + e.source().size() + 2;
  }
}

void WritePointCloudPly(const std::string& path, const PointCloud& cloud, bool binary) {
  CheckAttributeSizes(cloud.points.size(), cloud.normals.size(), cloud.colors.size(), path.c_str());
  open3d::geometry::PointCloud o3d;
  o3d.points_ = ToDouble(cloud.points);
  o3d.normals_ = ToDouble(cloud.normals);
  o3d.colors_ = ToUnit(cloud.colors);
  WriteFileAtomicallyVia(path, [&](const std::string& tmp) {
    open3d::io::WritePointCloudOption options(binary ? open3d::io::WritePointCloudOption::IsAscii::Binary
                                                     : open3d::io::WritePointCloudOption::IsAscii::Ascii);
    if (!open3d::io::WritePointCloudToPLY(tmp, o3d, options)) THROW_DATA_ERROR(path) << "cannot write PLY";
  });
}

void WritePointCloudPly(std::ostream& out, const PointCloud& cloud, bool binary) {
  TempPly tmp;
  WritePointCloudPly(tmp.path(), cloud, binary);
  CopyFileToStream(tmp.path(), out);
}

TriangleMesh ReadTriangleMeshPly(const std::string& path) {
  CheckPlyPath(path);
  open3d::geometry::TriangleMesh o3d;
  open3d::io::ReadTriangleMeshOptions options;
  if (!open3d::io::ReadTriangleMeshFromPLY(path, o3d, options)) {
    THROW_DATA_ERROR(path) << "cannot read PLY mesh (bad header, truncated data or no vertex element)";
  }
  if (o3d.vertices_.empty()) THROW_DATA_ERROR(path) << "PLY file has no vertices";
  TriangleMesh mesh;
  mesh.vertices = ToFloat(o3d.vertices_);
  CheckFinite(mesh.vertices, path, "coordinates");
  if (o3d.HasVertexNormals()) mesh.vertex_normals = ToFloat(o3d.vertex_normals_);
  if (o3d.HasVertexColors()) mesh.vertex_colors = ToBytes(o3d.vertex_colors_);
  mesh.triangles = o3d.triangles_;
  const int n = static_cast<int>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    if (t.minCoeff() < 0 || t.maxCoeff() >= n) {
      THROW_DATA_ERROR(path) << "face " << i << " references vertex " << (t.minCoeff() < 0 ? t.minCoeff() : t.maxCoeff())
                             << " of " << n;
    }
  }
  return mesh;
}

TriangleMesh ReadTriangleMeshPly(std::istream& in, const std::string& source) {
  TempPly tmp;
  CopyStreamToFile(in, tmp.path(), source);
  try {
    return ReadTriangleMeshPly(tmp.path());
  } catch (const DataError& e) {
    THROW_DATA_ERROR(source) << e.what() + e.source().size() + 2;
  }
}

void WriteTriangleMeshPly(const std::string& path, const TriangleMesh& mesh, bool binary) {
  CheckAttributeSizes(mesh.vertices.size(), mesh.vertex_normals.size(), mesh.vertex_colors.size(), path.c_str());
  open3d::geometry::TriangleMesh o3d;
  o3d.vertices_ = ToDouble(mesh.vertices);
  o3d.vertex_normals_ = ToDouble(mesh.vertex_normals);
  o3d.vertex_colors_ = ToUnit(mesh.vertex_colors);
  o3d.triangles_ = mesh.triangles;
  WriteFileAtomicallyVia(path, [&](const std::string& tmp) {
    if (!open3d::io::WriteTriangleMeshToPLY(tmp, o3d, /*write_ascii=*/!binary, /*compressed=*/false,
                                            /*write_vertex_normals=*/!mesh.vertex_normals.empty(),
                                            /*write_vertex_colors=*/!mesh.vertex_colors.empty(),
                                            /*write_triangle_uvs=*/false, /*print_progress=*/false)) {
      THROW_DATA_ERROR(path) << "cannot write PLY mesh";
    }
  });
}

void WriteTriangleMeshPly(std::ostream& out, const TriangleMesh& mesh, bool binary) {
  TempPly tmp;
  WriteTriangleMeshPly(tmp.path(), mesh, binary);
  CopyFileToStream(tmp.path(), out);
}

void WriteTriangleMeshObj(const std::string& path, const TriangleMesh& mesh) {
  CheckAttributeSizes(mesh.vertices.size(), mesh.vertex_normals.size(), mesh.vertex_colors.size(), path.c_str());
  const int n = static_cast<int>(mesh.vertices.size());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    THROW_CHECK(t.minCoeff() >= 0 && t.maxCoeff() < n) << path << ": triangle index out of range";
  }
  const bool normals = !mesh.vertex_normals.empty();
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out.precision(9);
        out << "# written by igev_io: " << mesh.vertices.size() << " vertices, " << mesh.triangles.size()
            << " triangles\n";
        for (size_t i = 0; i < mesh.vertices.size(); ++i) {
          const Eigen::Vector3f& v = mesh.vertices[i];
          out << "v " << v.x() << " " << v.y() << " " << v.z();
          // The common "v x y z r g b" extension (MeshLab, Open3D) with colours in [0, 1].
          if (!mesh.vertex_colors.empty()) {
            const auto& c = mesh.vertex_colors[i];
            out << " " << c[0] / 255.0 << " " << c[1] / 255.0 << " " << c[2] / 255.0;
          }
          out << "\n";
        }
        if (normals) {
          for (const Eigen::Vector3f& vn : mesh.vertex_normals) {
            out << "vn " << vn.x() << " " << vn.y() << " " << vn.z() << "\n";
          }
        }
        // OBJ indices are 1-based.
        for (const Eigen::Vector3i& t : mesh.triangles) {
          if (normals) {
            out << "f " << t[0] + 1 << "//" << t[0] + 1 << " " << t[1] + 1 << "//" << t[1] + 1 << " " << t[2] + 1
                << "//" << t[2] + 1 << "\n";
          } else {
            out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
          }
        }
      },
      /*binary=*/false);
}

}  // namespace igev::io
