#include "io/ply_format.h"

#include <algorithm>
#include <cctype>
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
uint8_t ColorFromValue(double v, PlyType type) {
  double scaled = v;
  if (type == PlyType::kFloat32 || type == PlyType::kFloat64) scaled = v * 255.0;
  if (type == PlyType::kUInt16) scaled = v / 257.0;
  if (!std::isfinite(scaled)) return 0;
  return static_cast<uint8_t>(std::lround(std::clamp(scaled, 0.0, 255.0)));
}

uint8_t ColorByte(const uint8_t* p, PlyType type, bool swap) { return ColorFromValue(LoadDouble(p, type, swap), type); }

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

// Indices of the vertex properties we use; -1 where absent.
struct VertexLayout {
  int x, y, z, nx, ny, nz, r, g, b;
  bool has_normals() const { return nx >= 0 && ny >= 0 && nz >= 0; }
  bool has_colors() const { return r >= 0 && g >= 0 && b >= 0; }
};

VertexLayout FindVertexLayout(const PlyElement& element, const std::string& source) {
  VertexLayout l;
  l.x = FindProperty(element, {"x"});
  l.y = FindProperty(element, {"y"});
  l.z = FindProperty(element, {"z"});
  if (l.x < 0 || l.y < 0 || l.z < 0) THROW_DATA_ERROR(source) << "vertex element lacks x, y or z";
  l.nx = FindProperty(element, {"nx"});
  l.ny = FindProperty(element, {"ny"});
  l.nz = FindProperty(element, {"nz"});
  l.r = FindProperty(element, {"red", "r", "diffuse_red"});
  l.g = FindProperty(element, {"green", "g", "diffuse_green"});
  l.b = FindProperty(element, {"blue", "b", "diffuse_blue"});
  for (int idx : {l.x, l.y, l.z, l.nx, l.ny, l.nz, l.r, l.g, l.b}) {
    if (idx >= 0 && element.properties[idx].is_list) {
      THROW_DATA_ERROR(source) << "vertex property '" << element.properties[idx].name << "' is a list";
    }
  }
  return l;
}

int FaceIndexProperty(const PlyElement& element, const std::string& source) {
  const int indices = FindProperty(element, {"vertex_indices", "vertex_index"});
  if (indices < 0 || !element.properties[indices].is_list) {
    THROW_DATA_ERROR(source) << "face element lacks a vertex_indices list";
  }
  return indices;
}

// Appends the fan triangulation of a polygon, checking its size and indices.
void AddPolygon(const std::vector<double>& polygon, uint64_t face, std::vector<Eigen::Vector3i>* triangles,
                const std::string& source) {
  if (polygon.size() < 3) THROW_DATA_ERROR(source) << "face " << face << " has " << polygon.size() << " vertices";
  for (double index : polygon) {
    if (!(index >= 0 && index <= 2147483647.0) || index != std::floor(index)) {
      THROW_DATA_ERROR(source) << "face " << face << " has invalid vertex index " << index;
    }
  }
  for (size_t k = 1; k + 1 < polygon.size(); ++k) {
    triangles->emplace_back(static_cast<int>(polygon[0]), static_cast<int>(polygon[k]), static_cast<int>(polygon[k + 1]));
  }
}

void CheckFaceIndices(const PlyData& data, const std::string& source) {
  const int num_vertices = static_cast<int>(data.vertices.size());
  for (size_t f = 0; f < data.triangles.size(); ++f) {
    if (data.triangles[f].maxCoeff() >= num_vertices) {
      THROW_DATA_ERROR(source) << "face " << f << " references vertex " << data.triangles[f].maxCoeff() << " of "
                               << num_vertices;
    }
  }
}

// Whitespace-separated numbers of an ASCII PLY body.
class AsciiTokens {
 public:
  AsciiTokens(const uint8_t* begin, const uint8_t* end, const std::string& source)
      : p_(reinterpret_cast<const char*>(begin)), end_(reinterpret_cast<const char*>(end)), source_(source) {}

  double Next(const std::string& element) {
    while (p_ < end_ && std::isspace(static_cast<unsigned char>(*p_))) ++p_;
    if (p_ >= end_) THROW_DATA_ERROR(source_) << "truncated: element '" << element << "' runs past the end of the file";
    const char* start = p_;
    while (p_ < end_ && !std::isspace(static_cast<unsigned char>(*p_))) ++p_;
    double value = 0;
    const auto [ptr, ec] = std::from_chars(start, p_, value);
    if (ec != std::errc() || ptr != p_) {
      THROW_DATA_ERROR(source_) << "bad number '" << std::string(start, std::min<size_t>(p_ - start, 32))
                                << "' in element '" << element << "'";
    }
    return value;
  }
  size_t remaining() const { return static_cast<size_t>(end_ - p_); }

 private:
  const char* p_;
  const char* end_;
  const std::string& source_;
};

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
      // A second format line (or element of the same name, below) would let parts of the file be
      // read under different rules: readers then disagree on which one counts.
      if (seen_format) THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": second 'format' line";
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
      for (const PlyElement& e : header.elements) {
        if (e.name == element.name) {
          THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": element '" << element.name << "' declared twice";
        }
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
      for (const PlyProperty& q : header.elements.back().properties) {
        if (q.name == prop.name) {
          THROW_DATA_ERROR(source) << "PLY header line " << line_no << ": property '" << prop.name << "' declared twice";
        }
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
      const VertexLayout layout = FindVertexLayout(element, source);
      const int x = layout.x, y = layout.y, z = layout.z, nx = layout.nx, ny = layout.ny, nz = layout.nz,
                r = layout.r, g = layout.g, b = layout.b;
      const bool has_normals = layout.has_normals();
      const bool has_colors = layout.has_colors();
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
      const int indices = FaceIndexProperty(element, source);
      const PlyProperty& prop = element.properties[indices];
      const size_t item = TypeSize(prop.type);
      out.triangles.reserve(static_cast<size_t>(element.count));
      std::vector<double> polygon;
      for (uint64_t f = 0; f < element.count; ++f) {
        const size_t length = RecordLayout(p, end, element, swap, &offsets, source);
        const uint8_t* list = p + offsets[indices];
        const size_t n = static_cast<size_t>(LoadDouble(list, prop.count_type, swap));
        polygon.resize(n);
        for (size_t k = 0; k < n; ++k) {
          polygon[k] = LoadDouble(list + TypeSize(prop.count_type) + k * item, prop.type, swap);
        }
        AddPolygon(polygon, f, &out.triangles, source);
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
  CheckFaceIndices(out, source);
  return out;
}

PlyData DecodeAsciiPly(const uint8_t* data, size_t size, const PlyHeader& header, const std::string& source) {
  THROW_CHECK(header.format == PlyFormat::kAscii);
  AsciiTokens tokens(data + header.data_offset, data + size, source);
  PlyData out;
  std::vector<double> values, polygon;
  for (const PlyElement& element : header.elements) {
    const size_t num_props = element.properties.size();
    if (num_props == 0 && element.count > 0) {
      THROW_DATA_ERROR(source) << "element '" << element.name << "' has no properties";
    }
    // A record of k numbers needs at least 2k - 1 bytes: bounds the count before allocating.
    if (num_props > 0 && element.count > (tokens.remaining() + 1) / (2 * num_props)) {
      THROW_DATA_ERROR(source) << "truncated: element '" << element.name << "' declares " << element.count
                               << " records, but only " << tokens.remaining() << " bytes remain";
    }
    const bool is_vertex = element.name == "vertex", is_face = element.name == "face";
    VertexLayout layout{};
    int indices = -1;
    if (is_vertex) {
      layout = FindVertexLayout(element, source);
      out.vertices.reserve(static_cast<size_t>(element.count));
    }
    if (is_face) indices = FaceIndexProperty(element, source);
    values.resize(num_props);
    for (uint64_t i = 0; i < element.count; ++i) {
      for (size_t k = 0; k < num_props; ++k) {
        const PlyProperty& prop = element.properties[k];
        values[k] = tokens.Next(element.name);
        if (!prop.is_list) continue;
        const double n = values[k];
        if (!(n >= 0) || n != std::floor(n) || n > static_cast<double>(tokens.remaining())) {
          THROW_DATA_ERROR(source) << "invalid list length " << n << " in element '" << element.name << "'";
        }
        polygon.resize(static_cast<size_t>(n));
        for (double& v : polygon) v = tokens.Next(element.name);
        if (static_cast<int>(k) == indices) AddPolygon(polygon, i, &out.triangles, source);
      }
      if (is_vertex) {
        const Eigen::Vector3f v(static_cast<float>(values[layout.x]), static_cast<float>(values[layout.y]),
                                static_cast<float>(values[layout.z]));
        if (!v.allFinite()) {
          THROW_DATA_ERROR(source) << "non-finite coordinates at vertex " << i << ": " << v.transpose();
        }
        out.vertices.push_back(v);
        if (layout.has_normals()) {
          out.normals.emplace_back(static_cast<float>(values[layout.nx]), static_cast<float>(values[layout.ny]),
                                   static_cast<float>(values[layout.nz]));
        }
        if (layout.has_colors()) {
          const auto& props = element.properties;
          out.colors.push_back({ColorFromValue(values[layout.r], props[layout.r].type),
                                ColorFromValue(values[layout.g], props[layout.g].type),
                                ColorFromValue(values[layout.b], props[layout.b].type)});
        }
      }
    }
  }
  CheckFaceIndices(out, source);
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
