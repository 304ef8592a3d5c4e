#include "eval/mat_reader.h"

#include <dlfcn.h>
#include <matio.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"

namespace igev::eval {
namespace {

// libmatio prints its own diagnostics to stderr by default; route them through our logger so a
// failing read produces one clear DataError instead of interleaved library noise.
void MatioLog(int log_level, char* message) {
  if (log_level & (MATIO_LOG_LEVEL_ERROR | MATIO_LOG_LEVEL_CRITICAL | MATIO_LOG_LEVEL_WARNING)) {
    LOG_DEBUG << "libmatio: " << message;
  }
}

void InitMatioLogging() {
  static std::once_flag flag;
  std::call_once(flag, [] { Mat_LogInitFunc("igev", &MatioLog); });
}

struct MatCloser {
  void operator()(mat_t* mat) const { Mat_Close(mat); }
};
struct MatVarFreer {
  void operator()(matvar_t* var) const { Mat_VarFree(var); }
};
using MatPtr = std::unique_ptr<mat_t, MatCloser>;
using MatVarPtr = std::unique_ptr<matvar_t, MatVarFreer>;

template <typename T>
void CopyAsDouble(const void* data, size_t n, std::vector<double>* out) {
  const T* values = static_cast<const T*>(data);
  out->resize(n);
  for (size_t i = 0; i < n; ++i) (*out)[i] = static_cast<double>(values[i]);
}

std::string ClassName(matio_classes c) {
  switch (c) {
    case MAT_C_EMPTY: return "empty";
    case MAT_C_CELL: return "cell";
    case MAT_C_STRUCT: return "struct";
    case MAT_C_OBJECT: return "object";
    case MAT_C_CHAR: return "char";
    case MAT_C_SPARSE: return "sparse";
    case MAT_C_FUNCTION: return "function";
    case MAT_C_OPAQUE: return "opaque";
    default: return "numeric";
  }
}

std::vector<std::string> ListVariables(mat_t* mat) {
  std::vector<std::string> names;
  Mat_Rewind(mat);
  while (matvar_t* info = Mat_VarReadNextInfo(mat)) {
    if (info->name != nullptr) names.emplace_back(info->name);
    Mat_VarFree(info);
  }
  return names;
}

std::string JoinNames(const std::vector<std::string>& names) {
  if (names.empty()) return "none";
  std::string joined;
  for (const std::string& name : names) joined += (joined.empty() ? "" : ", ") + name;
  return joined;
}

MatArray ConvertVariable(const matvar_t& var, const std::string& path) {
  MatArray array;
  array.name = var.name != nullptr ? var.name : "";
  if (var.isComplex) THROW_DATA_ERROR(path) << "variable '" << array.name << "' is complex";
  if (var.rank < 1 || var.dims == nullptr) {
    THROW_DATA_ERROR(path) << "variable '" << array.name << "' has no dimensions";
  }
  array.dims.assign(var.dims, var.dims + var.rank);
  array.is_logical = var.isLogical != 0;
  const size_t n = array.numel();
  if (n > 0 && var.data == nullptr) {
    THROW_DATA_ERROR(path) << "variable '" << array.name << "' has no data";
  }
  switch (var.class_type) {
    case MAT_C_DOUBLE: CopyAsDouble<double>(var.data, n, &array.data); break;
    case MAT_C_SINGLE: CopyAsDouble<float>(var.data, n, &array.data); break;
    case MAT_C_INT8: CopyAsDouble<int8_t>(var.data, n, &array.data); break;
    case MAT_C_UINT8: CopyAsDouble<uint8_t>(var.data, n, &array.data); break;
    case MAT_C_INT16: CopyAsDouble<int16_t>(var.data, n, &array.data); break;
    case MAT_C_UINT16: CopyAsDouble<uint16_t>(var.data, n, &array.data); break;
    case MAT_C_INT32: CopyAsDouble<int32_t>(var.data, n, &array.data); break;
    case MAT_C_UINT32: CopyAsDouble<uint32_t>(var.data, n, &array.data); break;
    case MAT_C_INT64: CopyAsDouble<int64_t>(var.data, n, &array.data); break;
    case MAT_C_UINT64: CopyAsDouble<uint64_t>(var.data, n, &array.data); break;
    default:
      THROW_DATA_ERROR(path) << "variable '" << array.name << "' is a " << ClassName(var.class_type)
                             << " array, expected a real numeric or logical array";
  }
  return array;
}

// Keeps a temporary copy of a stream's bytes for libmatio, removed on destruction.
class TempMatFile {
 public:
  TempMatFile(std::istream& in, const std::string& source) {
    std::string pattern = (std::filesystem::temp_directory_path() / "igev_mat_XXXXXX").string();
    std::vector<char> name(pattern.begin(), pattern.end());
    name.push_back('\0');
    const int fd = mkstemp(name.data());
    THROW_CHECK(fd >= 0) << "cannot create a temporary file for " << source;
    close(fd);
    path_ = name.data();
    std::ofstream out(path_, std::ios::binary);
    out << in.rdbuf();
    out.close();
    if (!out) {
      std::remove(path_.c_str());
      THROW_DATA_ERROR(source) << "cannot copy the stream to a temporary file";
    }
  }
  ~TempMatFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Replaces the temporary file name in DataErrors with the stream's source name.
template <typename Fn>
auto WithSource(const std::string& source, Fn&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const DataError& e) {
    const std::string& what = e.what();
    const std::string prefix = e.source() + ": ";
    throw DataError(source, what.compare(0, prefix.size(), prefix) == 0 ? what.substr(prefix.size())
                                                                          : what);
  }
}

// Returns the single value of a 1 x 1 array.
double Scalar(const MatArray& a, const std::string& path) {
  if (a.numel() != 1) {
    THROW_DATA_ERROR(path) << "variable '" << a.name << "' must be a scalar, has " << a.numel()
                           << " elements";
  }
  return a.data[0];
}

void CheckFinite(const MatArray& a, const std::string& path) {
  for (double v : a.data) {
    if (!std::isfinite(v)) {
      THROW_DATA_ERROR(path) << "variable '" << a.name << "' holds a non-finite value";
    }
  }
}

std::string DimsString(const std::vector<size_t>& dims) {
  std::string s;
  for (size_t d : dims) s += (s.empty() ? "" : "x") + std::to_string(d);
  return s;
}

uint32_t LoadU32(const uint8_t* p, bool big_endian) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v |= static_cast<uint32_t>(p[big_endian ? 3 - k : k]) << (8 * k);
  return v;
}

// libmatio's v4 reader trusts the sizes in each record header (a 28-byte file with a bogus name
// length made it allocate and clear 1.6 GB): walk the records first and reject one whose name or
// data runs past the end of the file.
void CheckMatV4Structure(const std::vector<uint8_t>& bytes, const std::string& path) {
  const size_t size = bytes.size();
  // type = M*1000 + O*100 + P*10 + T: M byte order (0..4), O = 0, P precision, T matrix type.
  auto valid_type = [](int32_t type) {
    return type >= 0 && type < 5000 && (type / 100) % 10 == 0 && (type / 10) % 10 <= 5 && type % 10 <= 2;
  };
  constexpr int kPrecisionBytes[6] = {8, 4, 4, 2, 2, 1};
  size_t offset = 0;
  if (size < 20) THROW_DATA_ERROR(path) << "not a MAT file (" << size << " bytes, no v4 or v5 header)";
  while (offset < size) {
    if (size - offset < 20) THROW_DATA_ERROR(path) << "truncated MAT v4 record header at byte " << offset;
    bool big_endian = false;
    int32_t type = static_cast<int32_t>(LoadU32(&bytes[offset], false));
    if (!valid_type(type)) {
      big_endian = true;
      type = static_cast<int32_t>(LoadU32(&bytes[offset], true));
    }
    if (!valid_type(type)) THROW_DATA_ERROR(path) << "not a MAT file (no v5 header, bad v4 record at byte " << offset << ")";
    const int64_t rows = static_cast<int32_t>(LoadU32(&bytes[offset + 4], big_endian));
    const int64_t cols = static_cast<int32_t>(LoadU32(&bytes[offset + 8], big_endian));
    const int64_t imagf = static_cast<int32_t>(LoadU32(&bytes[offset + 12], big_endian));
    const int64_t name_length = static_cast<int32_t>(LoadU32(&bytes[offset + 16], big_endian));
    offset += 20;
    if (rows < 0 || cols < 0 || (imagf != 0 && imagf != 1) || name_length < 1 ||
        static_cast<uint64_t>(name_length) > size - offset) {
      THROW_DATA_ERROR(path) << "corrupt MAT v4 record header at byte " << offset - 20;
    }
    offset += static_cast<size_t>(name_length);
    const uint64_t data_bytes = static_cast<uint64_t>(rows) * static_cast<uint64_t>(cols) *
                                static_cast<uint64_t>(kPrecisionBytes[(type / 10) % 10]) * (imagf + 1);
    if (data_bytes > size - offset) {
      THROW_DATA_ERROR(path) << "MAT v4 variable at byte " << offset << " needs " << data_bytes
                             << " bytes, the file has " << size - offset << " left";
    }
    offset += static_cast<size_t>(data_bytes);
  }
}

// The first `max_out` bytes of a zlib stream. zlib is resolved at run time from the copy libmatio
// already loaded (igev_eval does not link zlib itself); returns an empty buffer if it is missing.
std::vector<uint8_t> InflatePrefix(const uint8_t* data, size_t size, size_t max_out) {
  using InitFn = decltype(&::inflateInit_);
  using InflateFn = decltype(&::inflate);
  using EndFn = decltype(&::inflateEnd);
  static const auto init = reinterpret_cast<InitFn>(dlsym(RTLD_DEFAULT, "inflateInit_"));
  static const auto inflate_fn = reinterpret_cast<InflateFn>(dlsym(RTLD_DEFAULT, "inflate"));
  static const auto end = reinterpret_cast<EndFn>(dlsym(RTLD_DEFAULT, "inflateEnd"));
  std::vector<uint8_t> out;
  if (init == nullptr || inflate_fn == nullptr || end == nullptr) return out;
  z_stream stream{};
  if (init(&stream, ZLIB_VERSION, static_cast<int>(sizeof(z_stream))) != Z_OK) return out;
  out.resize(max_out);
  stream.next_in = const_cast<Bytef*>(data);
  stream.avail_in = static_cast<uInt>(std::min<size_t>(size, std::numeric_limits<uInt>::max()));
  stream.next_out = out.data();
  stream.avail_out = static_cast<uInt>(max_out);
  inflate_fn(&stream, Z_SYNC_FLUSH);
  out.resize(max_out - stream.avail_out);
  end(&stream);
  return out;
}

// One v5 data element tag: type and byte count, in the normal (8-byte) or small (4-byte) format.
struct MatTag {
  uint32_t type = 0;
  uint64_t nbytes = 0;
  size_t header = 8;  // bytes before the data
  size_t padded = 0;  // header + data, padded to 8 bytes
};

bool ReadMatTag(const uint8_t* p, size_t avail, bool big_endian, MatTag* tag) {
  if (avail < 8) return false;
  const uint32_t first = LoadU32(p, big_endian);
  if ((first >> 16) != 0) {  // small data element: bytes in the upper half, data in the next 4 bytes
    tag->type = first & 0xffff;
    tag->nbytes = first >> 16;
    tag->header = 4;
    tag->padded = 8;
    return tag->nbytes <= 4;
  }
  tag->type = first;
  tag->nbytes = LoadU32(p + 4, big_endian);
  tag->header = 8;
  tag->padded = 8 + ((tag->nbytes + 7) / 8) * 8;
  return true;
}

// Checks the header of one miMATRIX element (`m` holds at least its first bytes, `declared` its
// size) so that libmatio's allocations from the rank, the name length and the element count are
// bounded by the data actually present.
void CheckMatV5Matrix(const uint8_t* m, size_t avail, uint64_t declared, bool big_endian, const std::string& path,
                      size_t offset) {
  auto fail = [&](const char* what) { THROW_DATA_ERROR(path) << "corrupt MAT variable at byte " << offset << ": " << what; };
  const size_t limit = static_cast<size_t>(std::min<uint64_t>(avail, declared));
  size_t pos = 0;
  MatTag flags, dims, name, real;
  if (!ReadMatTag(m, limit, big_endian, &flags) || flags.type != 6 || flags.nbytes != 8 || limit < 16) {
    fail("bad array flags");
  }
  const uint32_t flag_word = LoadU32(m + flags.header, big_endian);
  const uint32_t array_class = flag_word & 0xff;
  pos += flags.padded;
  if (array_class == 1 || array_class == 2 || array_class == 3 || array_class == 5 || array_class > 15) {
    THROW_DATA_ERROR(path) << "variable at byte " << offset << " has MATLAB class " << array_class
                           << " (cell, struct, object, sparse, ...): only numeric, logical and char arrays are read";
  }
  if (!ReadMatTag(m + pos, limit - pos, big_endian, &dims) || dims.type != 5 || dims.nbytes % 4 != 0 ||
      dims.nbytes < 8 || dims.nbytes > 4 * 32 || dims.padded > limit - pos) {
    fail("bad dimensions");
  }
  uint64_t numel = 1;
  for (uint64_t k = 0; k < dims.nbytes / 4; ++k) {
    const int32_t d = static_cast<int32_t>(LoadU32(m + pos + dims.header + 4 * k, big_endian));
    if (d < 0) fail("negative dimension");
    numel = std::min<uint64_t>(numel * static_cast<uint64_t>(d), uint64_t{1} << 62);
  }
  pos += dims.padded;
  if (!ReadMatTag(m + pos, limit - pos, big_endian, &name) || name.type != 1 || name.padded > declared - pos) {
    fail("bad name");
  }
  pos += name.padded;
  if (pos > limit) fail("name too long");
  if (numel == 0) return;
  // Storage type sizes of miINT8 .. miUINT64 (1..14); matio converts to the class type on read.
  constexpr int kStorageBytes[15] = {0, 1, 1, 2, 2, 4, 4, 4, 0, 8, 0, 0, 8, 8, 0};
  if (!ReadMatTag(m + pos, limit - pos, big_endian, &real)) fail("missing data");
  const int storage = real.type < 15 ? kStorageBytes[real.type] : (real.type == 16 ? 1 : 0);  // 16: miUTF8
  if (storage == 0) fail("bad data type");
  if (declared - pos < real.header || real.nbytes > declared - pos - real.header ||
      numel > real.nbytes / static_cast<uint64_t>(storage)) {
    THROW_DATA_ERROR(path) << "corrupt MAT variable at byte " << offset << ": its dimensions need " << numel
                           << " elements, its data holds " << real.nbytes << " bytes";
  }
}

// Walks the top-level elements of a MAT file before libmatio sees it. libmatio (1.5) trusts the
// sizes it reads: a 181-byte v5 file whose compressed dimensions tag claimed 1.7 GB made it calloc
// that much. v7.3 (HDF5) files are left to libhdf5.
void CheckMatStructure(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  const size_t size = bytes.size();
  const bool v5_le = size >= 128 && bytes[126] == 'I' && bytes[127] == 'M';
  const bool v5_be = size >= 128 && bytes[126] == 'M' && bytes[127] == 'I';
  if (!v5_le && !v5_be) {
    CheckMatV4Structure(bytes, path);
    return;
  }
  const bool big_endian = v5_be;
  const uint32_t version = big_endian ? (bytes[124] << 8 | bytes[125]) : (bytes[125] << 8 | bytes[124]);
  if (version == 0x0200) return;  // v7.3: HDF5
  size_t offset = 128;
  while (offset < size) {
    MatTag tag;
    if (!ReadMatTag(&bytes[offset], size - offset, big_endian, &tag) || tag.nbytes > size - offset - tag.header) {
      THROW_DATA_ERROR(path) << "truncated or corrupt MAT element at byte " << offset;
    }
    const uint8_t* data = &bytes[offset + tag.header];
    if (tag.type == 14) {  // miMATRIX
      CheckMatV5Matrix(data, static_cast<size_t>(tag.nbytes), tag.nbytes, big_endian, path, offset);
    } else if (tag.type == 15) {  // miCOMPRESSED: a zlib stream holding one miMATRIX element
      const std::vector<uint8_t> head = InflatePrefix(data, static_cast<size_t>(tag.nbytes), 4096);
      MatTag inner;
      if (head.size() >= 8 && ReadMatTag(head.data(), head.size(), big_endian, &inner) && inner.type == 14) {
        // Deflate expands at most ~1032:1, so a larger claim cannot be backed by the stream.
        if (inner.nbytes > 1032 * tag.nbytes + 1024) {
          THROW_DATA_ERROR(path) << "corrupt compressed MAT variable at byte " << offset << ": claims "
                                 << inner.nbytes << " bytes from " << tag.nbytes << " compressed";
        }
        CheckMatV5Matrix(head.data() + 8, head.size() - 8, inner.nbytes, big_endian, path, offset);
      }
      // Otherwise not a matrix (or not inflatable): libmatio skips or rejects it on its own.
    }
    // Compressed elements are not padded; the others are, to 8 bytes.
    offset += tag.type == 15 ? tag.header + static_cast<size_t>(tag.nbytes)
                             : std::min<size_t>(tag.padded, size - offset);
  }
}

}  // namespace

size_t MatArray::numel() const {
  size_t n = 1;
  for (size_t d : dims) n *= d;
  return dims.empty() ? 0 : n;
}

std::vector<MatArray> ReadMatArrays(const std::string& path, const std::vector<std::string>& names) {
  InitMatioLogging();
  if (!FileExists(path)) THROW_DATA_ERROR(path) << "file does not exist";
  CheckMatStructure(path);
  MatPtr mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat) {
    THROW_DATA_ERROR(path) << "cannot open as a MAT file (not MAT v4/v5, or a v7.3/HDF5 file that "
                           << "libmatio " << MATIO_VERSION_STR << " was built without)";
  }
  std::vector<MatArray> arrays;
  for (const std::string& name : names) {
    MatVarPtr var(Mat_VarRead(mat.get(), name.c_str()));
    if (!var) {
      THROW_DATA_ERROR(path) << "missing variable '" << name
                             << "' (variables present: " << JoinNames(ListVariables(mat.get()))
                             << ")";
    }
    arrays.push_back(ConvertVariable(*var, path));
  }
  return arrays;
}

std::vector<MatArray> ReadMatArrays(std::istream& in, const std::string& source,
                                    const std::vector<std::string>& names) {
  TempMatFile temp(in, source);
  return WithSource(source, [&] { return ReadMatArrays(temp.path(), names); });
}

DtuObsMask ReadDtuObsMask(const std::string& path) {
  const std::vector<MatArray> arrays = ReadMatArrays(path, {"ObsMask", "BB", "Res"});
  const MatArray& mask = arrays[0];
  const MatArray& bb = arrays[1];
  const MatArray& res = arrays[2];

  DtuObsMask obs;
  // MATLAB drops trailing singleton dimensions, so a mask with d2 == 1 is stored with rank 2.
  std::vector<size_t> dims = mask.dims;
  while (dims.size() < 3) dims.push_back(1);
  for (size_t i = 3; i < dims.size(); ++i) {
    if (dims[i] != 1) {
      THROW_DATA_ERROR(path) << "ObsMask must be a 3-D array, has dimensions " << DimsString(mask.dims);
    }
  }
  for (int i = 0; i < 3; ++i) {
    if (dims[i] == 0 || dims[i] > static_cast<size_t>(std::numeric_limits<int>::max())) {
      THROW_DATA_ERROR(path) << "ObsMask has invalid dimensions " << DimsString(mask.dims);
    }
    obs.dims[i] = static_cast<int>(dims[i]);
  }
  obs.mask.resize(mask.data.size());
  for (size_t i = 0; i < mask.data.size(); ++i) {
    if (std::isnan(mask.data[i])) THROW_DATA_ERROR(path) << "ObsMask holds NaN";
    obs.mask[i] = mask.data[i] != 0 ? 1 : 0;
  }

  if (bb.dims.size() != 2 || bb.dims[0] != 2 || bb.dims[1] != 3) {
    THROW_DATA_ERROR(path) << "BB must be 2x3 (min row, max row), has dimensions "
                           << DimsString(bb.dims);
  }
  CheckFinite(bb, path);
  for (int c = 0; c < 3; ++c) {
    obs.bb_min[c] = bb.data[0 + 2 * c];  // column-major: BB(1, c+1)
    obs.bb_max[c] = bb.data[1 + 2 * c];  // BB(2, c+1)
  }
  CheckFinite(res, path);
  obs.res = Scalar(res, path);
  if (!(obs.res > 0)) THROW_DATA_ERROR(path) << "Res must be positive, is " << obs.res;
  return obs;
}

DtuObsMask ReadDtuObsMask(std::istream& in, const std::string& source) {
  TempMatFile temp(in, source);
  return WithSource(source, [&] { return ReadDtuObsMask(temp.path()); });
}

Eigen::Vector4d ReadDtuPlane(const std::string& path) {
  const std::vector<MatArray> arrays = ReadMatArrays(path, {"P"});
  const MatArray& p = arrays[0];
  if (p.numel() != 4 || p.dims.size() != 2 || (p.dims[0] != 1 && p.dims[1] != 1)) {
    THROW_DATA_ERROR(path) << "P must be a 4x1 plane, has dimensions " << DimsString(p.dims);
  }
  CheckFinite(p, path);
  return Eigen::Vector4d(p.data[0], p.data[1], p.data[2], p.data[3]);
}

Eigen::Vector4d ReadDtuPlane(std::istream& in, const std::string& source) {
  TempMatFile temp(in, source);
  return WithSource(source, [&] { return ReadDtuPlane(temp.path()); });
}

void WriteMatFile(const std::string& path, const std::vector<MatWriteVariable>& variables,
                  bool compress) {
  InitMatioLogging();
  WriteFileAtomicallyVia(path, [&](const std::string& tmp_path) {
    MatPtr mat(Mat_CreateVer(tmp_path.c_str(), nullptr, MAT_FT_MAT5));
    THROW_CHECK(mat != nullptr) << "cannot create MAT file " << tmp_path;
    for (const MatWriteVariable& v : variables) {
      std::vector<size_t> dims = v.dims;
      size_t n = 1;
      for (size_t d : dims) n *= d;
      THROW_CHECK_EQ(n, v.logical ? v.logical_data.size() : v.data.size()) << v.name;
      // matio does not modify the data when writing; the casts only satisfy its C signature.
      void* data = v.logical ? static_cast<void*>(const_cast<uint8_t*>(v.logical_data.data()))
                             : static_cast<void*>(const_cast<double*>(v.data.data()));
      MatVarPtr var(Mat_VarCreate(v.name.c_str(), v.logical ? MAT_C_UINT8 : MAT_C_DOUBLE,
                                  v.logical ? MAT_T_UINT8 : MAT_T_DOUBLE,
                                  static_cast<int>(dims.size()), dims.data(), data,
                                  MAT_F_DONT_COPY_DATA | (v.logical ? MAT_F_LOGICAL : 0)));
      THROW_CHECK(var != nullptr) << "cannot create MAT variable " << v.name;
      THROW_CHECK_EQ(Mat_VarWrite(mat.get(), var.get(),
                                  compress ? MAT_COMPRESSION_ZLIB : MAT_COMPRESSION_NONE),
                     0)
          << "cannot write MAT variable " << v.name << " to " << path;
    }
  });
}

void WriteDtuObsMask(const std::string& path, const DtuObsMask& obs) {
  MatWriteVariable mask;
  mask.name = "ObsMask";
  mask.dims = {static_cast<size_t>(obs.dims[0]), static_cast<size_t>(obs.dims[1]),
               static_cast<size_t>(obs.dims[2])};
  mask.logical = true;
  mask.logical_data = obs.mask;
  MatWriteVariable bb;
  bb.name = "BB";
  bb.dims = {2, 3};
  bb.data = {obs.bb_min[0], obs.bb_max[0], obs.bb_min[1], obs.bb_max[1], obs.bb_min[2], obs.bb_max[2]};
  MatWriteVariable res;
  res.name = "Res";
  res.dims = {1, 1};
  res.data = {obs.res};
  WriteMatFile(path, {mask, bb, res});
}

void WriteDtuPlane(const std::string& path, const Eigen::Vector4d& plane) {
  MatWriteVariable p;
  p.name = "P";
  p.dims = {4, 1};
  p.data = {plane[0], plane[1], plane[2], plane[3]};
  WriteMatFile(path, {p});
}

}  // namespace igev::eval
