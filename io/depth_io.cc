#include "io/depth_io.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <istream>
#include <limits>
#include <ostream>
#include <vector>

#include "io/base/check.h"
#include "io/base/file_util.h"

namespace igev::io {
namespace {

constexpr bool kHostLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
// Largest map we accept when a stream cannot tell its size (no seeking): 2^30 floats (4 GiB).
constexpr uint64_t kMaxUnsizedValues = uint64_t(1) << 30;

// Bytes left between the current position and the end, or -1 if the stream cannot seek.
int64_t RemainingBytes(std::istream& in) {
  // A header read that hit the end set eof (and fail, so tellg() would say "unknown"): nothing is left.
  if (in.eof()) return 0;
  const std::streampos here = in.tellg();
  if (here < 0) return -1;
  in.seekg(0, std::ios::end);
  const std::streampos end = in.tellg();
  in.seekg(here);
  if (end < 0 || !in) {
    in.clear();
    in.seekg(here);
    return -1;
  }
  return static_cast<int64_t>(end - here);
}

void ByteSwap32(float* values, size_t count) {
  auto* bytes = reinterpret_cast<uint8_t*>(values);
  for (size_t i = 0; i < count; ++i, bytes += 4) {
    std::swap(bytes[0], bytes[3]);
    std::swap(bytes[1], bytes[2]);
  }
}

// Checks that `values` floats can be read: against the stream size when known, else a fixed cap.
void CheckPayloadSize(std::istream& in, uint64_t values, const std::string& source, const char* what) {
  const int64_t remaining = RemainingBytes(in);
  if (remaining >= 0) {
    if (values > static_cast<uint64_t>(remaining) / 4) {
      THROW_DATA_ERROR(source) << "truncated: " << what << " needs " << values * 4 << " bytes of data, file has "
                               << remaining;
    }
  } else if (values > kMaxUnsizedValues) {
    THROW_DATA_ERROR(source) << what << " is implausibly large (" << values << " values)";
  }
}

void ReadFloats(std::istream& in, float* data, size_t count, const std::string& source) {
  in.read(reinterpret_cast<char*>(data), static_cast<std::streamsize>(count * sizeof(float)));
  if (static_cast<size_t>(in.gcount()) != count * sizeof(float)) {
    THROW_DATA_ERROR(source) << "truncated: expected " << count * sizeof(float) << " bytes of float data, got "
                             << in.gcount();
  }
}

void WriteFloatsLittleEndian(std::ostream& out, const float* data, size_t count) {
  if (kHostLittleEndian) {
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(count * sizeof(float)));
  } else {
    std::vector<float> swapped(data, data + count);
    ByteSwap32(swapped.data(), count);
    out.write(reinterpret_cast<const char*>(swapped.data()), static_cast<std::streamsize>(count * sizeof(float)));
  }
}

void CheckFloatMap(const cv::Mat& map, const char* what) {
  THROW_CHECK(!map.empty()) << what << ": empty map";
  THROW_CHECK(map.depth() == CV_32F) << what << ": expected a float32 map, got type " << map.type();
  THROW_CHECK(map.dims == 2) << what << ": expected a 2-D map";
}

// Reads one whitespace-delimited PFM header token (PFM allows any whitespace between fields).
std::string ReadHeaderToken(std::istream& in, const std::string& source, const char* what) {
  std::string token;
  int c = in.get();
  while (c != EOF && std::isspace(c)) c = in.get();
  while (c != EOF && !std::isspace(c)) {
    token.push_back(static_cast<char>(c));
    if (token.size() > 64) THROW_DATA_ERROR(source) << "bad PFM header: " << what << " token too long";
    c = in.get();
  }
  if (token.empty()) THROW_DATA_ERROR(source) << "truncated PFM header: missing " << what;
  // `c` is the single whitespace character that ends the token (after the scale it ends the header).
  return token;
}

int64_t ParseHeaderInt(const std::string& token, const std::string& source, const char* what) {
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(token.c_str(), &end, 10);
  // A token may hold a NUL byte: "655\0junk" must not parse as 655.
  if (end == token.c_str() || end != token.c_str() + token.size() || errno == ERANGE) {
    THROW_DATA_ERROR(source) << "bad PFM header: " << what << " '" << token << "' is not an integer";
  }
  return value;
}

}  // namespace

cv::Mat ReadPfm(const std::string& path) {
  std::ifstream in = OpenInputFile(path);
  return ReadPfm(in, path);
}

cv::Mat ReadPfm(std::istream& in, const std::string& source) {
  const std::string magic = ReadHeaderToken(in, source, "magic");
  int channels = 0;
  if (magic == "Pf") {
    channels = 1;
  } else if (magic == "PF") {
    channels = 3;
  } else {
    THROW_DATA_ERROR(source) << "not a PFM file (magic '" << magic.substr(0, 8) << "', expected 'Pf' or 'PF')";
  }
  const int64_t width = ParseHeaderInt(ReadHeaderToken(in, source, "width"), source, "width");
  const int64_t height = ParseHeaderInt(ReadHeaderToken(in, source, "height"), source, "height");
  const std::string scale_token = ReadHeaderToken(in, source, "scale");
  char* end = nullptr;
  const double scale = std::strtod(scale_token.c_str(), &end);
  if (end == scale_token.c_str() || end != scale_token.c_str() + scale_token.size() || !std::isfinite(scale) ||
      scale == 0) {
    THROW_DATA_ERROR(source) << "bad PFM header: scale/endianness '" << scale_token
                             << "' must be a finite non-zero number";
  }
  if (width <= 0 || height <= 0 || width > (1 << 24) || height > (1 << 24)) {
    THROW_DATA_ERROR(source) << "bad PFM size " << width << " x " << height;
  }
  const uint64_t count = static_cast<uint64_t>(width) * static_cast<uint64_t>(height) * channels;
  CheckPayloadSize(in, count, source, "PFM image");

  cv::Mat map(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(CV_32F, channels));
  const size_t row_values = static_cast<size_t>(width) * channels;
  const bool swap = (scale < 0) != kHostLittleEndian;
  // PFM stores the bottom row first.
  for (int64_t r = height - 1; r >= 0; --r) {
    float* row = map.ptr<float>(static_cast<int>(r));
    ReadFloats(in, row, row_values, source);
    if (swap) ByteSwap32(row, row_values);
  }
  return map;
}

void WritePfm(const std::string& path, const cv::Mat& map) {
  CheckFloatMap(map, path.c_str());
  WriteFileAtomically(path, [&](std::ostream& out) { WritePfm(out, map); });
}

void WritePfm(std::ostream& out, const cv::Mat& map) {
  CheckFloatMap(map, "WritePfm");
  THROW_CHECK(map.channels() == 1 || map.channels() == 3)
      << "PFM holds 1 or 3 channels, got " << map.channels();
  // Little-endian ('-1.0' scale), the common choice of the MVSNet family and Middlebury.
  out << (map.channels() == 1 ? "Pf" : "PF") << "\n" << map.cols << " " << map.rows << "\n-1.0\n";
  const size_t row_values = static_cast<size_t>(map.cols) * map.channels();
  for (int r = map.rows - 1; r >= 0; --r) WriteFloatsLittleEndian(out, map.ptr<float>(r), row_values);
  if (!out) THROW_DATA_ERROR("PFM output") << "write failed";
}

cv::Mat ReadColmapArray(const std::string& path) {
  std::ifstream in = OpenInputFile(path);
  return ReadColmapArray(in, path);
}

cv::Mat ReadColmapArray(std::istream& in, const std::string& source) {
  // Header "W&H&C&": three decimal numbers each terminated by '&'.
  int64_t dims[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i) {
    std::string digits;
    int c = in.get();
    while (c != EOF && c != '&') {
      if (!std::isdigit(c) || digits.size() >= 10) {
        THROW_DATA_ERROR(source) << "not a COLMAP array: bad header (expected 'width&height&channels&')";
      }
      digits.push_back(static_cast<char>(c));
      c = in.get();
    }
    if (c == EOF) THROW_DATA_ERROR(source) << "truncated COLMAP array header";
    if (digits.empty()) THROW_DATA_ERROR(source) << "not a COLMAP array: empty header field";
    dims[i] = std::stoll(digits);
  }
  const int64_t width = dims[0], height = dims[1], channels = dims[2];
  if (width <= 0 || height <= 0 || width > (1 << 24) || height > (1 << 24)) {
    THROW_DATA_ERROR(source) << "bad COLMAP array size " << width << " x " << height;
  }
  if (channels <= 0 || channels > CV_CN_MAX) {
    THROW_DATA_ERROR(source) << "bad COLMAP array channel count " << channels;
  }
  const uint64_t plane = static_cast<uint64_t>(width) * static_cast<uint64_t>(height);
  const uint64_t count = plane * channels;
  const int64_t remaining = RemainingBytes(in);
  CheckPayloadSize(in, count, source, "COLMAP array");
  if (remaining >= 0 && static_cast<uint64_t>(remaining) != count * 4) {
    THROW_DATA_ERROR(source) << "size mismatch: header " << width << "&" << height << "&" << channels
                             << "& needs " << count * 4 << " bytes of data, file has " << remaining;
  }

  std::vector<float> planar(count);
  ReadFloats(in, planar.data(), count, source);
  if (!kHostLittleEndian) ByteSwap32(planar.data(), count);
  cv::Mat map(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(CV_32F, static_cast<int>(channels)));
  for (int r = 0; r < map.rows; ++r) {
    float* row = map.ptr<float>(r);
    for (int col = 0; col < map.cols; ++col) {
      for (int ch = 0; ch < channels; ++ch) {
        row[col * channels + ch] = planar[ch * plane + static_cast<uint64_t>(r) * width + col];
      }
    }
  }
  return map;
}

void WriteColmapArray(const std::string& path, const cv::Mat& map) {
  CheckFloatMap(map, path.c_str());
  WriteFileAtomically(path, [&](std::ostream& out) { WriteColmapArray(out, map); });
}

void WriteColmapArray(std::ostream& out, const cv::Mat& map) {
  CheckFloatMap(map, "WriteColmapArray");
  const int channels = map.channels();
  out << map.cols << "&" << map.rows << "&" << channels << "&";
  const size_t plane = static_cast<size_t>(map.cols) * map.rows;
  std::vector<float> planar(plane * channels);
  for (int r = 0; r < map.rows; ++r) {
    const float* row = map.ptr<float>(r);
    for (int col = 0; col < map.cols; ++col) {
      for (int ch = 0; ch < channels; ++ch) {
        planar[ch * plane + static_cast<size_t>(r) * map.cols + col] = row[col * channels + ch];
      }
    }
  }
  WriteFloatsLittleEndian(out, planar.data(), planar.size());
  if (!out) THROW_DATA_ERROR("COLMAP array output") << "write failed";
}

cv::Mat ReadFloatMap(const std::string& path) {
  const std::string ext = LowerExtension(path);
  if (ext == ".pfm") return ReadPfm(path);
  if (ext == ".bin") return ReadColmapArray(path);
  THROW_DATA_ERROR(path) << "unknown float map extension '" << ext << "' (expected .pfm or .bin)";
}

}  // namespace igev::io
