// PLY I/O, hand-written (ply_format.cc) rather than through Open3D 0.16, for three measured reasons:
// - Reading: Open3D's rply-based reader spends 3.0 s of CPU on a 10M-point binary cloud (one
//   callback per value, colours and coordinates widened to double); the memory-mapped decoder here
//   spends 1.0 s. Clouds of 10M+ points are the normal output of fusion and input of the DTU
//   evaluation.
// - Robustness: Open3D's ASCII mesh reader crashes (SEGV in AddTrianglesByEarClipping) on
//   malformed face lists, found by fuzzing; readers here must throw a DataError instead.
// - Writing: Open3D writes x y z and normals as double (twice the size of COLMAP's and the DTU
//   tools' float32 fused.ply) and ASCII with 6 significant digits (%g), which does not round-trip
//   float coordinates.
// Interoperability with Open3D (files written by one, read by the other) is checked in
// point_cloud_test.cc.
#include "io/point_cloud.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <iterator>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/ply_format.h"

namespace igev::io {
namespace {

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

void CheckPlyPath(const std::string& path) {
  if (!FileExists(path)) {
    if (DirExists(path)) THROW_DATA_ERROR(path) << "is a directory, expected a PLY file";
    THROW_DATA_ERROR(path) << "file does not exist";
  }
}

void CheckAttributeSizes(size_t vertices, size_t normals, size_t colors, const std::string& what) {
  THROW_CHECK(normals == 0 || normals == vertices) << what << ": " << normals << " normals for " << vertices
                                                   << " vertices";
  THROW_CHECK(colors == 0 || colors == vertices) << what << ": " << colors << " colors for " << vertices
                                                 << " vertices";
}

void CheckTriangles(const TriangleMesh& mesh, const std::string& what) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    THROW_CHECK(t.minCoeff() >= 0 && t.maxCoeff() < n)
        << what << ": triangle " << i << " (" << t.transpose() << ") indexes outside " << n << " vertices";
  }
}

// Decodes any PLY (binary of either endianness, or ASCII) and requires at least one vertex.
internal::PlyData DecodePly(const uint8_t* data, size_t size, const std::string& source) {
  const internal::PlyHeader header = internal::ParsePlyHeader(data, size, source);
  internal::PlyData decoded = header.format == internal::PlyFormat::kAscii
                                  ? internal::DecodeAsciiPly(data, size, header, source)
                                  : internal::DecodeBinaryPly(data, size, header, source);
  if (decoded.vertices.empty()) THROW_DATA_ERROR(source) << "PLY file has no vertices";
  return decoded;
}

PointCloud ToCloud(internal::PlyData&& data) {
  PointCloud cloud;
  cloud.points = std::move(data.vertices);
  cloud.normals = std::move(data.normals);
  cloud.colors = std::move(data.colors);
  return cloud;
}

TriangleMesh ToMesh(internal::PlyData&& data) {
  TriangleMesh mesh;
  mesh.vertices = std::move(data.vertices);
  mesh.vertex_normals = std::move(data.normals);
  mesh.vertex_colors = std::move(data.colors);
  mesh.triangles = std::move(data.triangles);
  return mesh;
}

}  // namespace

PointCloud ReadPointCloudPly(const std::string& path) {
  CheckPlyPath(path);
  const MappedFile file(path);
  return ToCloud(DecodePly(file.data(), file.size(), path));
}

PointCloud ReadPointCloudPly(std::istream& in, const std::string& source) {
  const std::vector<uint8_t> bytes = ReadStreamBytes(in, source);
  return ToCloud(DecodePly(bytes.data(), bytes.size(), source));
}

void WritePointCloudPly(const std::string& path, const PointCloud& cloud, bool binary) {
  CheckAttributeSizes(cloud.points.size(), cloud.normals.size(), cloud.colors.size(), path);
  WriteFileAtomically(path, [&](std::ostream& out) { WritePointCloudPly(out, cloud, binary); });
}

void WritePointCloudPly(std::ostream& out, const PointCloud& cloud, bool binary) {
  CheckAttributeSizes(cloud.points.size(), cloud.normals.size(), cloud.colors.size(), "WritePointCloudPly");
  internal::WritePly(out, cloud.points, cloud.normals, cloud.colors, nullptr, binary);
}

TriangleMesh ReadTriangleMeshPly(const std::string& path) {
  CheckPlyPath(path);
  const MappedFile file(path);
  return ToMesh(DecodePly(file.data(), file.size(), path));
}

TriangleMesh ReadTriangleMeshPly(std::istream& in, const std::string& source) {
  const std::vector<uint8_t> bytes = ReadStreamBytes(in, source);
  return ToMesh(DecodePly(bytes.data(), bytes.size(), source));
}

void WriteTriangleMeshPly(const std::string& path, const TriangleMesh& mesh, bool binary) {
  CheckAttributeSizes(mesh.vertices.size(), mesh.vertex_normals.size(), mesh.vertex_colors.size(), path);
  CheckTriangles(mesh, path);
  WriteFileAtomically(path, [&](std::ostream& out) { WriteTriangleMeshPly(out, mesh, binary); });
}

void WriteTriangleMeshPly(std::ostream& out, const TriangleMesh& mesh, bool binary) {
  CheckAttributeSizes(mesh.vertices.size(), mesh.vertex_normals.size(), mesh.vertex_colors.size(),
                      "WriteTriangleMeshPly");
  CheckTriangles(mesh, "WriteTriangleMeshPly");
  internal::WritePly(out, mesh.vertices, mesh.vertex_normals, mesh.vertex_colors, &mesh.triangles, binary);
}

void WriteTriangleMeshObj(const std::string& path, const TriangleMesh& mesh) {
  CheckAttributeSizes(mesh.vertices.size(), mesh.vertex_normals.size(), mesh.vertex_colors.size(), path);
  CheckTriangles(mesh, path);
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
