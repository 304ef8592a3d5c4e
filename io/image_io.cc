#include "io/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"

namespace igev::io {
namespace {

std::string TypeName(const cv::Mat& image) {
  static const char* kDepths[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  return std::string("CV_") + kDepths[image.depth()] + "C" + std::to_string(image.channels());
}

// imread with a DataError naming the file. EXIF orientation is ignored on purpose: the authors'
// loaders (PIL Image.open) and COLMAP see the stored pixel grid, and so must we.
cv::Mat ReadOrThrow(const std::string& path, int flags) {
  if (!FileExists(path)) {
    if (DirExists(path)) THROW_DATA_ERROR(path) << "is a directory, expected an image file";
    THROW_DATA_ERROR(path) << "image file does not exist";
  }
  cv::Mat image;
  try {
    image = cv::imread(path, flags | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    THROW_DATA_ERROR(path) << "cannot decode image: " << e.what();
  }
  if (image.empty()) THROW_DATA_ERROR(path) << "cannot decode image (corrupt or unsupported format)";
  return image;
}

void ImwriteOrThrow(const std::string& path, const cv::Mat& image) {
  WriteFileAtomicallyVia(path, [&](const std::string& tmp) {
    bool ok = false;
    try {
      ok = cv::imwrite(tmp, image);
    } catch (const cv::Exception& e) {
      THROW_DATA_ERROR(path) << "cannot write image: " << e.what();
    }
    if (!ok) THROW_DATA_ERROR(path) << "cannot write image (unsupported extension or I/O error)";
  });
}

uint32_t BigEndian32(const uint8_t* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

// PNG: the IHDR chunk is first, width and height at bytes 16..23.
bool PngSize(std::istream& in, cv::Size* size) {
  uint8_t header[24];
  if (!in.read(reinterpret_cast<char*>(header), sizeof(header))) return false;
  static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!std::equal(kSignature, kSignature + 8, header) || !std::equal(header + 12, header + 16, "IHDR")) {
    return false;
  }
  const uint32_t w = BigEndian32(header + 16), h = BigEndian32(header + 20);
  if (w == 0 || h == 0 || w > (1u << 30) || h > (1u << 30)) return false;
  *size = cv::Size(static_cast<int>(w), static_cast<int>(h));
  return true;
}

// JPEG: walk the marker segments up to the first start-of-frame (SOF0..SOF15 except DHT/JPG/DAC).
bool JpegSize(std::istream& in, cv::Size* size) {
  uint8_t soi[2];
  if (!in.read(reinterpret_cast<char*>(soi), 2) || soi[0] != 0xFF || soi[1] != 0xD8) return false;
  for (int segments = 0; segments < 10000; ++segments) {
    int c = in.get();
    while (c == 0xFF) c = in.get();  // fill bytes
    if (c == EOF) return false;
    const int marker = c;
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) continue;  // no length
    if (marker == 0xD9 || marker == 0xDA) return false;  // end of image / start of scan before a frame
    uint8_t len_bytes[2];
    if (!in.read(reinterpret_cast<char*>(len_bytes), 2)) return false;
    const int length = (len_bytes[0] << 8) | len_bytes[1];
    if (length < 2) return false;
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      uint8_t frame[5];
      if (!in.read(reinterpret_cast<char*>(frame), 5)) return false;
      const int h = (frame[1] << 8) | frame[2], w = (frame[3] << 8) | frame[4];
      if (w == 0 || h == 0) return false;
      *size = cv::Size(w, h);
      return true;
    }
    in.seekg(length - 2, std::ios::cur);
    if (!in) return false;
  }
  return false;
}

}  // namespace

cv::Mat ReadImageRgb(const std::string& path) {
  cv::Mat bgr = ReadOrThrow(path, cv::IMREAD_COLOR);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

cv::Mat ReadImageGray(const std::string& path) { return ReadOrThrow(path, cv::IMREAD_GRAYSCALE); }

cv::Mat ReadImage16(const std::string& path) {
  cv::Mat image = ReadOrThrow(path, cv::IMREAD_UNCHANGED);
  if (image.type() != CV_16UC1) {
    THROW_DATA_ERROR(path) << "expected a 16-bit single-channel image, got " << TypeName(image);
  }
  return image;
}

cv::Size ReadImageSize(const std::string& path) {
  {
    std::ifstream in = OpenInputFile(path);
    cv::Size size;
    const std::string ext = LowerExtension(path);
    if (ext == ".png" && PngSize(in, &size)) return size;
    in.clear();
    in.seekg(0);
    if ((ext == ".jpg" || ext == ".jpeg") && JpegSize(in, &size)) return size;
  }
  // Other formats (or headers we could not parse): decode fully.
  return ReadOrThrow(path, cv::IMREAD_UNCHANGED).size();
}

void WriteImageRgb(const std::string& path, const cv::Mat& rgb) {
  THROW_CHECK(!rgb.empty()) << path << ": empty image";
  THROW_CHECK(rgb.type() == CV_8UC3) << path << ": WriteImageRgb expects CV_8UC3, got " << TypeName(rgb);
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  ImwriteOrThrow(path, bgr);
}

void WriteImageRaw(const std::string& path, const cv::Mat& image) {
  THROW_CHECK(!image.empty()) << path << ": empty image";
  THROW_CHECK(image.type() == CV_8UC1 || image.type() == CV_16UC1)
      << path << ": WriteImageRaw expects CV_8UC1 or CV_16UC1, got " << TypeName(image);
  if (image.depth() == CV_16U) {
    const std::string ext = LowerExtension(path);
    // JPEG and most other encoders would silently reduce 16-bit data to 8 bits.
    THROW_CHECK(ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".pgm")
        << path << ": 16-bit images need a .png, .tif or .pgm file";
  }
  ImwriteOrThrow(path, image);
}

cv::Mat ColorizeMap(const cv::Mat& map, float lo, float hi, bool invalid_nonpositive) {
  THROW_CHECK(!map.empty()) << "ColorizeMap: empty map";
  THROW_CHECK(map.channels() == 1) << "ColorizeMap: expects a single-channel map, got " << map.channels();
  cv::Mat values;
  map.convertTo(values, CV_32F);
  cv::Mat valid(values.size(), CV_8UC1);
  std::vector<float> valid_values;
  for (int r = 0; r < values.rows; ++r) {
    const float* row = values.ptr<float>(r);
    uint8_t* mask = valid.ptr<uint8_t>(r);
    for (int c = 0; c < values.cols; ++c) {
      const bool ok = std::isfinite(row[c]) && (!invalid_nonpositive || row[c] > 0);
      mask[c] = ok ? 255 : 0;
      if (ok && lo >= hi) valid_values.push_back(row[c]);
    }
  }
  if (lo >= hi) {
    // Robust range: 2nd and 98th percentiles of the valid values, so a few outliers do not wash out
    // the preview.
    if (valid_values.empty()) return cv::Mat::zeros(map.size(), CV_8UC3);
    auto percentile = [&](double q) {
      const size_t k = static_cast<size_t>(q * (valid_values.size() - 1));
      std::nth_element(valid_values.begin(), valid_values.begin() + k, valid_values.end());
      return valid_values[k];
    };
    lo = percentile(0.02);
    hi = percentile(0.98);
    if (!(hi > lo)) hi = lo + std::max(1e-6f, std::abs(lo) * 1e-6f);
  }
  cv::Mat gray(values.size(), CV_8UC1);
  const float scale = 255.0f / (hi - lo);
  for (int r = 0; r < values.rows; ++r) {
    const float* row = values.ptr<float>(r);
    uint8_t* out = gray.ptr<uint8_t>(r);
    for (int c = 0; c < values.cols; ++c) {
      const float v = std::isfinite(row[c]) ? (row[c] - lo) * scale : 0.0f;
      out[c] = static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 255.0f)));
    }
  }
  cv::Mat bgr, rgb;
  cv::applyColorMap(gray, bgr, cv::COLORMAP_TURBO);
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.setTo(cv::Scalar::all(0), valid == 0);
  return rgb;
}

bool IsImageFile(const std::string& path) {
  static const std::set<std::string> kExtensions = {".png", ".jpg", ".jpeg", ".ppm", ".pgm", ".bmp",
                                                     ".tif", ".tiff", ".webp"};
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && kExtensions.count(LowerExtension(path));
}

}  // namespace igev::io
