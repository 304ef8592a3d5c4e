// Internal: the PLY header model, binary and ASCII PLY decoders and a PLY writer, behind io/point_cloud.h.
//
// PLY layout: "ply", "format ascii|binary_little_endian|binary_big_endian 1.0", any "comment" /
// "obj_info" lines, then per element "element <name> <count>" followed by its properties
// ("property <type> <name>" or "property list <count type> <item type> <name>"), "end_header", then
// the element records in header order. Types: char uchar short ushort int uint float double (or
// int8 uint8 int16 uint16 int32 uint32 float32 float64). We use the element "vertex" (x y z, nx ny nz,
// red green blue) and "face" (list vertex_indices or vertex_index); other elements and properties
// are skipped.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace igev::io::internal {

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };
enum class PlyType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::kUInt8;  // lists only
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t data_offset = 0;  // byte offset of the first record, just after "end_header\n"
};

// Parses the header at the start of `data`; throws DataError naming `source` on a malformed header.
PlyHeader ParsePlyHeader(const uint8_t* data, size_t size, const std::string& source);

// Vertex and face data decoded from a PLY file.
struct PlyData {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> normals;        // empty unless nx ny nz exist
  std::vector<std::array<uint8_t, 3>> colors;  // empty unless red green blue exist
  std::vector<Eigen::Vector3i> triangles;      // polygons are fan-triangulated
};

// Decodes a binary (either endianness) PLY held in memory. Every count is checked against the bytes
// left before anything is allocated; truncation, unknown vertex references and non-finite
// coordinates throw DataError naming `source`.
PlyData DecodeBinaryPly(const uint8_t* data, size_t size, const PlyHeader& header, const std::string& source);

// The same for an ASCII PLY (numbers separated by any whitespace).
PlyData DecodeAsciiPly(const uint8_t* data, size_t size, const PlyHeader& header, const std::string& source);

// Writes vertices (float32 x y z), optional float32 normals, optional uchar colours and, when
// `with_faces`, a face element (uchar count, int indices), as binary little-endian or ASCII.
void WritePly(std::ostream& out, const std::vector<Eigen::Vector3f>& vertices,
              const std::vector<Eigen::Vector3f>& normals, const std::vector<std::array<uint8_t, 3>>& colors,
              const std::vector<Eigen::Vector3i>* triangles, bool binary);

}  // namespace igev::io::internal
