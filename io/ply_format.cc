#include "io/ply_format.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ostream>
#include <sstream>

#include "io/base/check.h"

namespace igev::io::internal {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the PLY writer assumes a little-endian host");

// Headers are small; a file without "end_header" in its first MiB is not a PLY we can use.
constexpr size_t kMaxHeaderBytes = 1 << 20;

bool ParseType(const std::string& name, PlyType* type) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},       {"uchar", PlyType::kUInt8},
      {"uint8", PlyType::kUInt8},   {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUInt16}, {"uint16", PlyType::kUInt16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},   {"uint", PlyType::kUInt32},     {"uint32", PlyType::kUInt32},
      {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, t] : kNames) {
    if (name == n) {
      *type = t;
      return true;
    }
  }
  return false;
}

size_t TypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUInt8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUInt16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUInt32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

template <typename T>
T Load(const uint8_t* p, bool swap) {
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

double LoadDouble(const uint8_t* p, PlyType type, bool swap) {
  switch (type) {
    case PlyType::kInt8:
      return Load<int8_t>(p, swap);
    case PlyType::kUInt8:
      return Load<uint8_t>(p, swap);
    case PlyType::kInt16:
      return Load<int16_t>(p, swap);
    case PlyType::kUInt16:
      return Load<uint16_t>(p, swap);
    case PlyType::kInt32:
      return Load<int32_t>(p, swap);
    case PlyType::kUInt32:
      return Load<uint32_t>(p, swap);
    case PlyType::kFloat32:
      return Load<float>(p, swap);
    case PlyType::kFloat64:
      return Load<double>(p, swap);
  }
  return 0;
}

// Colour channel to a byte: integer types are taken as 0..255 (ushort as 0..65535), floating
// types as 0..1, as MeshLab and Open3D do.
uint8_t ColorByte(const uint8_t* p, PlyType type, bool swap) {
  const double v = LoadDouble(p, type, swap);
  double scaled = v;
  if (type == PlyType::kFloat32 || type == PlyType::kFloat64) scaled = v * 255.0;
  if (type == PlyType::kUInt16) scaled = v / 257.0;
  if (!std::isfinite(scaled)) return 0;
  return static_cast<uint8_t>(std::lround(std::clamp(scaled, 0.0, 255.0)));
}

int FindProperty(const PlyElement& element, std::initializer_list<const char*> names) {
  for (size_t i = 0; i < element.properties.size(); ++i) {
    for (const char* name : names) {
      if (element.properties[i].name == name) return static_cast<int>(i);
    }
  }
  return -1;
}

// Walks one record starting at `p`, filling the byte offset of every property (for lists: of the
// count) and returning the record length; throws if the record runs past `end`.
size_t RecordLayout(const uint8_t* p, const uint8_t* end, const PlyElement& element, bool swap,
                    std::vector<size_t>* offsets, const std::string& source) {
  size_t offset = 0;
  const size_t available = static_cast<size_t>(end - p);
  for (size_t i = 0; i < element.properties.size(); ++i) {
    const PlyProperty& prop = element.properties[i];
    (*offsets)[i] = offset;
    if (!prop.is_list) {
      offset += TypeSize(prop.type);
      continue;
    }
    const size_t count_size = TypeSize(prop.count_type);
    if (offset + count_size > available) THROW_DATA_ERROR(source) << "truncated in element '" << element.name << "'";
    const double n = LoadDouble(p + offset, prop.count_type, swap);
    if (!(n >= 0) || n > 1e9) {
      THROW_DATA_ERROR(source) << "invalid list length " << n << " in element '" << element.name << "'";
    }
    offset += count_size + static_cast<size_t>(n) * TypeSize(prop.type);
  }
  if (offset > available) {
    THROW_DATA_ERROR(source) << "truncated: element '" << element.name << "' runs past the end of the file";
  }
  return offset;
}

std::string FormatFloat(float value) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  THROW_CHECK(ec == std::errc());
  return std::string(buf, ptr);
}

}  // namespace

PlyHeader ParsePlyHeader(const uint8_t* data, size_t size, const std::string& source) {
  PlyHeader header;
  size_t pos = 0;
  int line_no = 0;
  bool seen_format = false;
  auto next_line = [&](std::string* line) {
    if (pos >= size || pos >= kMaxHeaderBytes) return false;
    const uint8_t* nl = static_cast<const uint8_t*>(std::memchr(data + pos, '\n', size - pos));
    const size_t end = nl ? static_cast<size_t>(nl - data) : size;
    line->assign(reinterpret_cast<const char*>(data + pos), end - pos);
    if (!line->empty() && line->back() == '\r') line->pop_back();
    pos = nl ? end + 1 : size;
    ++line_no;
    return true;
  };
  std::string line;
  if (!next_line(&line) || line != "ply") THROW_DATA_ERROR(source) << "not a PLY file (first line must be 'ply')";
  for (;;) {
    if (!next_line(&line)) THROW_DATA_ERROR(source) << "PLY header without 'end_header'";
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      std::string format, version;
      words >> format >> version;
      if (format == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (format == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (format == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBigEndian;
      } else {
        THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": unknown format '" << format << "'";
      }
      seen_format = true;
    } else if (keyword == "element") {
      PlyElement element;
      std::string count;
      words >> element.name >> count;
      const auto [ptr, ec] = std::from_chars(count.data(), count.data() + count.size(), element.count);
      if (element.name.empty() || ec != std::errc() || ptr != count.data() + count.size()) {
        THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": bad element line '" << line << "'";
      }
      header.elements.push_back(element);
    } else if (keyword == "property") {
      if (header.elements.empty()) {
        THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": property before any element";
      }
      PlyProperty prop;
      std::string type;
      words >> type;
      bool ok = true;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type;
        prop.is_list = true;
        ok = ParseType(count_type, &prop.count_type) && ParseType(item_type, &prop.type) &&
             prop.count_type != PlyType::kFloat32 && prop.count_type != PlyType::kFloat64;
      } else {
        ok = ParseType(type, &prop.type);
      }
      words >> prop.name;
      if (!ok || prop.name.empty()) {
        THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": bad property line '" << line << "'";
      }
      header.elements.back().properties.push_back(prop);
    } else {
      THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": unknown keyword '" << keyword << "'";
    }
  }
  if (!seen_format) THROW_DATA_ERROR(source) << "PLY header has no format line";
  header.data_offset = pos;
  return header;
}

PlyData DecodeBinaryPly(const uint8_t* data, size_t size, const PlyHeader& header, const std::string& source) {
  THROW_CHECK(header.format != PlyFormat::kAscii);
  const bool swap = header.format == PlyFormat::kBinaryBigEndian;
  const uint8_t* p = data + header.data_offset;
  const uint8_t* const end = data + size;
  PlyData out;
  for (const PlyElement& element : header.elements) {
    // The smallest possible record bounds the count before anything is allocated.
    size_t min_record = 0;
    bool fixed = true;
    for (const PlyProperty& prop : element.properties) {
      min_record += prop.is_list ? TypeSize(prop.count_type) : TypeSize(prop.type);
      fixed = fixed && !prop.is_list;
    }
    const size_t remaining = static_cast<size_t>(end - p);
    if (min_record == 0 && element.count > 0) {
      THROW_DATA_ERROR(source) << "element '" << element.name << "' has no properties";
    }
    if (min_record > 0 && element.count > remaining / min_record) {
      THROW_DATA_ERROR(source) << "truncated: element '" << element.name << "' declares " << element.count
                               << " records of at least " << min_record << " bytes, but " << remaining
                               << " bytes remain";
    }
    std::vector<size_t> offsets(element.properties.size());
    if (fixed && element.count > 0) RecordLayout(p, end, element, swap, &offsets, source);

    if (element.name == "vertex") {
      const int x = FindProperty(element, {"x"}), y = FindProperty(element, {"y"}), z = FindProperty(element, {"z"});
      if (x < 0 || y < 0 || z < 0) THROW_DATA_ERROR(source) << "vertex element lacks x, y or z";
      const int nx = FindProperty(element, {"nx"}), ny = FindProperty(element, {"ny"}),
                nz = FindProperty(element, {"nz"});
      const int r = FindProperty(element, {"red", "r", "diffuse_red"}),
                g = FindProperty(element, {"green", "g", "diffuse_green"}),
                b = FindProperty(element, {"blue", "b", "diffuse_blue"});
      const bool has_normals = nx >= 0 && ny >= 0 && nz >= 0;
      const bool has_colors = r >= 0 && g >= 0 && b >= 0;
      for (int idx : {x, y, z, nx, ny, nz, r, g, b}) {
        if (idx >= 0 && element.properties[idx].is_list) {
          THROW_DATA_ERROR(source) << "vertex property '" << element.properties[idx].name << "' is a list";
        }
      }
      const auto& props = element.properties;
      const size_t n = static_cast<size_t>(element.count);
      out.vertices.resize(n);
      if (has_normals) out.normals.resize(n);
      if (has_colors) out.colors.resize(n);
      // Fast path for the common float32 x y z layout.
      const bool float_xyz = props[x].type == PlyType::kFloat32 && props[y].type == PlyType::kFloat32 &&
                             props[z].type == PlyType::kFloat32 && !swap;
      for (size_t i = 0; i < n; ++i) {
        const size_t length = fixed ? min_record : RecordLayout(p, end, element, swap, &offsets, source);
        Eigen::Vector3f& v = out.vertices[i];
        if (float_xyz) {
          std::memcpy(&v.x(), p + offsets[x], 4);
          std::memcpy(&v.y(), p + offsets[y], 4);
          std::memcpy(&v.z(), p + offsets[z], 4);
        } else {
          v = Eigen::Vector3f(static_cast<float>(LoadDouble(p + offsets[x], props[x].type, swap)),
                              static_cast<float>(LoadDouble(p + offsets[y], props[y].type, swap)),
                              static_cast<float>(LoadDouble(p + offsets[z], props[z].type, swap)));
        }
        if (!v.allFinite()) {
          THROW_DATA_ERROR(source) << "non-finite coordinates at vertex " << i << ": " << v.transpose();
        }
        if (has_normals) {
          out.normals[i] = Eigen::Vector3f(static_cast<float>(LoadDouble(p + offsets[nx], props[nx].type, swap)),
                                           static_cast<float>(LoadDouble(p + offsets[ny], props[ny].type, swap)),
                                           static_cast<float>(LoadDouble(p + offsets[nz], props[nz].type, swap)));
        }
        if (has_colors) {
          out.colors[i] = {ColorByte(p + offsets[r], props[r].type, swap), ColorByte(p + offsets[g], props[g].type, swap),
                           ColorByte(p + offsets[b], props[b].type, swap)};
        }
        p += length;
      }
    } else if (element.name == "face") {
      const int indices = FindProperty(element, {"vertex_indices", "vertex_index"});
      if (indices < 0 || !element.properties[indices].is_list) {
        THROW_DATA_ERROR(source) << "face element lacks a vertex_indices list";
      }
      const PlyProperty& prop = element.properties[indices];
      const size_t item = TypeSize(prop.type);
      out.triangles.reserve(static_cast<size_t>(element.count));
      std::vector<int> polygon;
      for (uint64_t f = 0; f < element.count; ++f) {
        const size_t length = RecordLayout(p, end, element, swap, &offsets, source);
        const uint8_t* list = p + offsets[indices];
        const size_t n = static_cast<size_t>(LoadDouble(list, prop.count_type, swap));
        if (n < 3) THROW_DATA_ERROR(source) << "face " << f << " has " << n << " vertices";
        polygon.resize(n);
        for (size_t k = 0; k < n; ++k) {
          const double index = LoadDouble(list + TypeSize(prop.count_type) + k * item, prop.type, swap);
          if (!(index >= 0 && index <= 2147483647.0)) {
            THROW_DATA_ERROR(source) << "face " << f << " has invalid vertex index " << index;
          }
          polygon[k] = static_cast<int>(index);
        }
        for (size_t k = 1; k + 1 < n; ++k) out.triangles.emplace_back(polygon[0], polygon[k], polygon[k + 1]);
        p += length;
      }
    } else {
      // Elements we do not use (edges, materials, ...) are skipped.
      if (fixed) {
        p += static_cast<size_t>(element.count) * min_record;
      } else {
        for (uint64_t i = 0; i < element.count; ++i) p += RecordLayout(p, end, element, swap, &offsets, source);
      }
    }
  }
  const int num_vertices = static_cast<int>(out.vertices.size());
  for (size_t f = 0; f < out.triangles.size(); ++f) {
    if (out.triangles[f].maxCoeff() >= num_vertices) {
      THROW_DATA_ERROR(source) << "face " << f << " references vertex " << out.triangles[f].maxCoeff() << " of "
                               << num_vertices;
    }
  }
  return out;
}

void WritePly(std::ostream& out, const std::vector<Eigen::Vector3f>& vertices,
              const std::vector<Eigen::Vector3f>& normals, const std::vector<std::array<uint8_t, 3>>& colors,
              const std::vector<Eigen::Vector3i>* triangles, bool binary) {
  const bool has_normals = !normals.empty();
  const bool has_colors = !colors.empty();
  THROW_CHECK(!has_normals || normals.size() == vertices.size())
      << normals.size() << " normals for " << vertices.size() << " vertices";
  THROW_CHECK(!has_colors || colors.size() == vertices.size())
      << colors.size() << " colours for " << vertices.size() << " vertices";
  out << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\ncomment written by igev_io\n"
      << "element vertex " << vertices.size() << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (has_normals) out << "property float nx\nproperty float ny\nproperty float nz\n";
  if (has_colors) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (triangles != nullptr) out << "element face " << triangles->size() << "\nproperty list uchar int vertex_indices\n";
  out << "end_header\n";

  if (binary) {
    const size_t record = 12 + (has_normals ? 12 : 0) + (has_colors ? 3 : 0);
    constexpr size_t kChunk = 1 << 16;
    std::vector<char> buffer(kChunk * record);
    for (size_t begin = 0; begin < vertices.size(); begin += kChunk) {
      const size_t count = std::min(kChunk, vertices.size() - begin);
      char* q = buffer.data();
      for (size_t i = begin; i < begin + count; ++i) {
        std::memcpy(q, vertices[i].data(), 12);
        q += 12;
        if (has_normals) {
          std::memcpy(q, normals[i].data(), 12);
          q += 12;
        }
        if (has_colors) {
          std::memcpy(q, colors[i].data(), 3);
          q += 3;
        }
      }
      out.write(buffer.data(), static_cast<std::streamsize>(count * record));
    }
    if (triangles != nullptr) {
      for (const Eigen::Vector3i& t : *triangles) {
        char face[13];
        face[0] = 3;
        std::memcpy(face + 1, t.data(), 12);
        out.write(face, sizeof(face));
      }
    }
  } else {
    // Shortest round-trip formatting: ASCII files read back to the same floats.
    std::string line;
    for (size_t i = 0; i < vertices.size(); ++i) {
      line.clear();
      for (int k = 0; k < 3; ++k) line += (k ? " " : "") + FormatFloat(vertices[i][k]);
      if (has_normals) {
        for (int k = 0; k < 3; ++k) line += " " + FormatFloat(normals[i][k]);
      }
      if (has_colors) {
        for (int k = 0; k < 3; ++k) line += " " + std::to_string(colors[i][k]);
      }
      line += "\n";
      out << line;
    }
    if (triangles != nullptr) {
      for (const Eigen::Vector3i& t : *triangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
    }
  }
  if (!out) THROW_DATA_ERROR("PLY output") << "write failed";
}

}  // namespace igev::io::internal
