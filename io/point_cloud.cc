// PLY I/O. What is hand-written here and why (the issue asks to hand-write only what no dependency
// does):
// - Binary PLY is decoded by ply_format.cc: Open3D 0.16's rply-based reader needed 3.3 s for 10M
//   points on an idle core and over 2 s for 2M on a loaded CI machine (one callback per value),
//   while a memcpy decoder takes a fraction of a second; binary clouds of 10M+ points are the
//   normal output of fusion and the input of the DTU evaluation.
// - PLY is written by ply_format.cc: Open3D writes x y z and normals as double (twice the size of
//   COLMAP's and the DTU tools' float32 fused.ply) and ASCII with 6 significant digits (%g), which
//   does not round-trip float coordinates.
// - ASCII PLY is read with Open3D (it covers the many loose variants of the ASCII format).
#include "io/point_cloud.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/ply_format.h"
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

std::vector<std::array<uint8_t, 3>> ToBytes(const std::vector<Eigen::Vector3d>& in) {
  std::vector<std::array<uint8_t, 3>> out(in.size());
  for (size_t i = 0; i < in.size(); ++i) out[i] = {ToByte(in[i].x()), ToByte(in[i].y()), ToByte(in[i].z())};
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

// A read-only memory map of a whole file. Reading a 150 MB cloud into a vector costs a memset and a
// copy, and page faults are expensive on virtual machines; the map shares the page cache instead.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY);
    if (fd_ < 0) THROW_DATA_ERROR(path) << "cannot open for reading";
    struct stat st;
    if (::fstat(fd_, &st) != 0) THROW_DATA_ERROR(path) << "cannot stat";
    size_ = static_cast<size_t>(st.st_size);
    if (size_ == 0) return;
    void* map = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd_, 0);
    if (map == MAP_FAILED) THROW_DATA_ERROR(path) << "cannot map file";
    data_ = static_cast<const uint8_t*>(map);
  }
  ~MappedFile() {
    if (data_ != nullptr) ::munmap(const_cast<uint8_t*>(data_), size_);
    if (fd_ >= 0) ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const uint8_t* data() const { return data_ != nullptr ? data_ : reinterpret_cast<const uint8_t*>(""); }
  size_t size() const { return size_; }

 private:
  int fd_ = -1;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

std::vector<uint8_t> ReadStreamBytes(std::istream& in, const std::string& source) {
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) THROW_DATA_ERROR(source) << "read error";
  return bytes;
}

void CheckTriangles(const TriangleMesh& mesh, const std::string& what) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    THROW_CHECK(t.minCoeff() >= 0 && t.maxCoeff() < n)
        << what << ": triangle " << i << " (" << t.transpose() << ") indexes outside " << n << " vertices";
  }
}

// ASCII PLY goes through Open3D's reader (rply), which needs a file name: `file` when the data came
// from one, else a temporary copy. Errors name `source`.
template <typename Geometry, typename ReadFn>
void ReadAsciiWithOpen3D(const uint8_t* data, size_t size, const std::string& source, const std::string& file,
                         Geometry* geometry, ReadFn read) {
  std::unique_ptr<TempPly> tmp;
  std::string name = file;
  if (name.empty()) {
    tmp = std::make_unique<TempPly>();
    name = tmp->path();
    std::ofstream out(name, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!out) THROW_DATA_ERROR(source) << "cannot write temporary file " << name;
  }
  if (!read(name, *geometry)) {
    THROW_DATA_ERROR(source) << "cannot read ASCII PLY (malformed or truncated data, or no vertices)";
  }
}

PointCloud CloudFromPly(const uint8_t* data, size_t size, const std::string& source, const std::string& file) {
  const internal::PlyHeader header = internal::ParsePlyHeader(data, size, source);
  PointCloud cloud;
  if (header.format != internal::PlyFormat::kAscii) {
    internal::PlyData decoded = internal::DecodeBinaryPly(data, size, header, source);
    cloud.points = std::move(decoded.vertices);
    cloud.normals = std::move(decoded.normals);
    cloud.colors = std::move(decoded.colors);
  } else {
    open3d::geometry::PointCloud o3d;
    ReadAsciiWithOpen3D(data, size, source, file, &o3d, [](const std::string& name, open3d::geometry::PointCloud& g) {
      open3d::io::ReadPointCloudOption options;
      options.format = "ply";
      return open3d::io::ReadPointCloudFromPLY(name, g, options);
    });
    cloud.points = ToFloat(o3d.points_);
    if (o3d.HasNormals()) cloud.normals = ToFloat(o3d.normals_);
    if (o3d.HasColors()) cloud.colors = ToBytes(o3d.colors_);
  }
  if (cloud.points.empty()) THROW_DATA_ERROR(source) << "PLY file has no vertices";
  CheckFinite(cloud.points, source, "coordinates");
  return cloud;
}

TriangleMesh MeshFromPly(const uint8_t* data, size_t size, const std::string& source, const std::string& file) {
  const internal::PlyHeader header = internal::ParsePlyHeader(data, size, source);
  TriangleMesh mesh;
  if (header.format != internal::PlyFormat::kAscii) {
    internal::PlyData decoded = internal::DecodeBinaryPly(data, size, header, source);
    mesh.vertices = std::move(decoded.vertices);
    mesh.vertex_normals = std::move(decoded.normals);
    mesh.vertex_colors = std::move(decoded.colors);
    mesh.triangles = std::move(decoded.triangles);
  } else {
    open3d::geometry::TriangleMesh o3d;
    ReadAsciiWithOpen3D(data, size, source, file, &o3d, [](const std::string& name, open3d::geometry::TriangleMesh& g) {
      open3d::io::ReadTriangleMeshOptions options;
      return open3d::io::ReadTriangleMeshFromPLY(name, g, options);
    });
    mesh.vertices = ToFloat(o3d.vertices_);
    if (o3d.HasVertexNormals()) mesh.vertex_normals = ToFloat(o3d.vertex_normals_);
    if (o3d.HasVertexColors()) mesh.vertex_colors = ToBytes(o3d.vertex_colors_);
    mesh.triangles = o3d.triangles_;
  }
  if (mesh.vertices.empty()) THROW_DATA_ERROR(source) << "PLY file has no vertices";
  CheckFinite(mesh.vertices, source, "coordinates");
  const int n = static_cast<int>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    if (t.minCoeff() < 0 || t.maxCoeff() >= n) {
      THROW_DATA_ERROR(source) << "face " << i << " references vertex "
                               << (t.minCoeff() < 0 ? t.minCoeff() : t.maxCoeff()) << " of " << n;
    }
  }
  return mesh;
}

}  // namespace

PointCloud ReadPointCloudPly(const std::string& path) {
  CheckPlyPath(path);
  const MappedFile file(path);
  return CloudFromPly(file.data(), file.size(), path, path);
}

PointCloud ReadPointCloudPly(std::istream& in, const std::string& source) {
  const std::vector<uint8_t> bytes = ReadStreamBytes(in, source);
  return CloudFromPly(bytes.data(), bytes.size(), source, "");
}

void WritePointCloudPly(const std::string& path, const PointCloud& cloud, bool binary) {
  CheckAttributeSizes(cloud.points.size(), cloud.normals.size(), cloud.colors.size(), path.c_str());
  WriteFileAtomically(path, [&](std::ostream& out) { WritePointCloudPly(out, cloud, binary); });
}

void WritePointCloudPly(std::ostream& out, const PointCloud& cloud, bool binary) {
  CheckAttributeSizes(cloud.points.size(), cloud.normals.size(), cloud.colors.size(), "WritePointCloudPly");
  internal::WritePly(out, cloud.points, cloud.normals, cloud.colors, nullptr, binary);
}

TriangleMesh ReadTriangleMeshPly(const std::string& path) {
  CheckPlyPath(path);
  const MappedFile file(path);
  return MeshFromPly(file.data(), file.size(), path, path);
}

TriangleMesh ReadTriangleMeshPly(std::istream& in, const std::string& source) {
  const std::vector<uint8_t> bytes = ReadStreamBytes(in, source);
  return MeshFromPly(bytes.data(), bytes.size(), source, "");
}

void WriteTriangleMeshPly(const std::string& path, const TriangleMesh& mesh, bool binary) {
  CheckAttributeSizes(mesh.vertices.size(), mesh.vertex_normals.size(), mesh.vertex_colors.size(), path.c_str());
  WriteFileAtomically(path, [&](std::ostream& out) { WriteTriangleMeshPly(out, mesh, binary); });
}

void WriteTriangleMeshPly(std::ostream& out, const TriangleMesh& mesh, bool binary) {
  CheckAttributeSizes(mesh.vertices.size(), mesh.vertex_normals.size(), mesh.vertex_colors.size(),
                      "WriteTriangleMeshPly");
  CheckTriangles(mesh, "WriteTriangleMeshPly");
  internal::WritePly(out, mesh.vertices, mesh.vertex_normals, mesh.vertex_colors, &mesh.triangles, binary);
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
