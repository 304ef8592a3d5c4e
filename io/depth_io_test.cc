#include "io/depth_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "tests/testing.h"

namespace igev::io {
namespace {

cv::Mat RandomMap(int rows, int cols, int channels, uint32_t seed) {
  cv::Mat map(rows, cols, CV_MAKETYPE(CV_32F, channels));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-100, 100);
  for (int r = 0; r < rows; ++r) {
    float* row = map.ptr<float>(r);
    for (int i = 0; i < cols * channels; ++i) row[i] = u(rng);
  }
  return map;
}

bool BitwiseEqual(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int r = 0; r < a.rows; ++r) {
    if (std::memcmp(a.ptr(r), b.ptr(r), a.cols * a.elemSize()) != 0) return false;
  }
  return true;
}

using igev::testing::ExpectDataError;

cv::Mat ParsePfm(const std::string& bytes) {
  std::istringstream in(bytes);
  return ReadPfm(in, "test.pfm");
}

cv::Mat ParseBin(const std::string& bytes) {
  std::istringstream in(bytes);
  return ReadColmapArray(in, "test.bin");
}

std::string FloatBytes(const std::vector<float>& values, bool big_endian = false) {
  std::string bytes(values.size() * 4, '\0');
  std::memcpy(bytes.data(), values.data(), bytes.size());
  if (big_endian) {
    for (size_t i = 0; i < bytes.size(); i += 4) {
      std::swap(bytes[i], bytes[i + 3]);
      std::swap(bytes[i + 1], bytes[i + 2]);
    }
  }
  return bytes;
}

TEST(Pfm, RoundTripOneAndThreeChannels) {
  for (int channels : {1, 3}) {
    cv::Mat map = RandomMap(7, 5, channels, 3 + channels);
    map.at<float>(0, 0) = std::numeric_limits<float>::infinity();
    std::stringstream buffer;
    WritePfm(buffer, map);
    const std::string bytes = buffer.str();
    EXPECT_EQ(bytes.substr(0, 2), channels == 1 ? "Pf" : "PF");
    const cv::Mat back = ReadPfm(buffer, "buffer");
    EXPECT_TRUE(BitwiseEqual(map, back)) << channels;
  }
}

TEST(Pfm, WritesBottomRowFirstLittleEndian) {
  cv::Mat map(2, 2, CV_32FC1);
  map.at<float>(0, 0) = 1;  // top row
  map.at<float>(0, 1) = 2;
  map.at<float>(1, 0) = 3;  // bottom row
  map.at<float>(1, 1) = 4;
  std::stringstream buffer;
  WritePfm(buffer, map);
  EXPECT_EQ(buffer.str(), "Pf\n2 2\n-1.0\n" + FloatBytes({3, 4, 1, 2}));
}

TEST(Pfm, ReadsBigEndianAndLooseWhitespace) {
  // Scale > 0 means big-endian; header fields may be separated by any whitespace.
  const cv::Mat map = ParsePfm("Pf \n2 1 \n1.0\n" + FloatBytes({1.5f, -2.0f}, /*big_endian=*/true));
  ASSERT_EQ(map.size(), cv::Size(2, 1));
  EXPECT_EQ(map.at<float>(0, 0), 1.5f);
  EXPECT_EQ(map.at<float>(0, 1), -2.0f);
  // Three channels, two rows: file row 0 is the bottom image row.
  const cv::Mat rgb = ParsePfm("PF\n1 2\n-1\n" + FloatBytes({1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(rgb.type(), CV_32FC3);
  EXPECT_EQ(rgb.at<cv::Vec3f>(1, 0), cv::Vec3f(1, 2, 3));
  EXPECT_EQ(rgb.at<cv::Vec3f>(0, 0), cv::Vec3f(4, 5, 6));
}

TEST(Pfm, BadInput) {
  ExpectDataError([] { ParsePfm("P6\n2 2\n255\n"); }, "not a PFM");
  ExpectDataError([] { ParsePfm(""); }, "missing magic");
  ExpectDataError([] { ParsePfm("Pf\n2 2\n-1\n" + FloatBytes({1, 2, 3})); }, "truncated");
  ExpectDataError([] { ParsePfm("Pf\n0 2\n-1\n"); }, "bad PFM size");
  ExpectDataError([] { ParsePfm("Pf\n-3 2\n-1\n"); }, "bad PFM size");
  ExpectDataError([] { ParsePfm("Pf\nab 2\n-1\n"); }, "not an integer");
  ExpectDataError([] { ParsePfm("Pf\n2 2\n0\n" + FloatBytes({1, 2, 3, 4})); }, "scale");
  ExpectDataError([] { ParsePfm("Pf\n2 2\n"); }, "missing scale");
  // Absurd size against a small file: rejected before allocating.
  ExpectDataError([] { ParsePfm("Pf\n100000000 2\n-1\n" + FloatBytes({1, 2})); }, "bad PFM size");
  ExpectDataError([] { ParsePfm("Pf\n1000000 1000000\n-1\n" + FloatBytes({1, 2})); }, "truncated");
  ExpectDataError([] { ReadPfm("/nonexistent/x.pfm"); }, "/nonexistent/x.pfm");
}

TEST(Pfm, WriterRejectsWrongTypes) {
  std::stringstream buffer;
  EXPECT_THROW(WritePfm(buffer, cv::Mat(2, 2, CV_8UC1, cv::Scalar(0))), Error);
  EXPECT_THROW(WritePfm(buffer, cv::Mat(2, 2, CV_32FC2, cv::Scalar(0))), Error);
  EXPECT_THROW(WritePfm(buffer, cv::Mat()), Error);
}

TEST(Pfm, AtomicPathWrite) {
  const std::string dir = testing::CreateTestDir("pfm");
  const std::string path = JoinPath(dir, "depth.pfm");
  const cv::Mat map = RandomMap(4, 6, 1, 9);
  WritePfm(path, map);
  EXPECT_TRUE(BitwiseEqual(ReadFloatMap(path), map));
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1u);  // no temporary left behind
}

TEST(Pfm, ReadsFixtureDepthMaps) {
  IGEV_SHARED_OR_SKIP(dir, "fixtures/fusion_dtu_layout/pred/depth_est");
  IGEV_SHARED_OR_SKIP(gt_dir, "fixtures/fusion_dtu_layout/scan/depth_gt");
  for (int view = 0; view < 8; ++view) {
    char name[32];
    std::snprintf(name, sizeof(name), "%08d.pfm", view);
    const cv::Mat est = ReadPfm(JoinPath(dir, name));
    const cv::Mat gt = ReadPfm(JoinPath(gt_dir, name));
    ASSERT_EQ(est.size(), cv::Size(160, 128));
    ASSERT_EQ(est.type(), CV_32FC1);
    ASSERT_EQ(gt.size(), est.size());
    // The prediction is the ground truth with 0.2% noise plus outliers: most pixels where the ground
    // truth is valid agree within 1%. A flipped row order or endianness would break this.
    int valid = 0, close = 0;
    for (int r = 0; r < gt.rows; ++r) {
      for (int c = 0; c < gt.cols; ++c) {
        const float g = gt.at<float>(r, c), e = est.at<float>(r, c);
        ASSERT_TRUE(std::isfinite(g));
        if (g <= 0) continue;
        ++valid;
        close += std::abs(e - g) < 0.01f * g;
      }
    }
    EXPECT_GT(valid, static_cast<int>(gt.total() / 4));
    if (view == 0) {
      // Row order: the image top is sky (0) and the bottom row is the nearest part of the floor,
      // one constant depth across the row (file row 0 of a PFM is the image bottom).
      for (int c = 0; c < gt.cols; ++c) {
        EXPECT_EQ(gt.at<float>(0, c), 0.0f);
        EXPECT_NEAR(gt.at<float>(gt.rows - 1, c), 282.9108f, 1e-3f);
      }
    }
    EXPECT_GT(close, valid * 8 / 10) << name;
  }
}

TEST(Pfm, ReadsMiddleburyWithInfinity) {
  IGEV_SHARED_OR_SKIP(dir, "data/middlebury2014-Q");
  const std::vector<std::pair<std::string, cv::Size>> scenes = {{"Adirondack", {718, 496}},
                                                                {"ArtL", {347, 277}},
                                                                {"Motorcycle", {741, 497}},
                                                                {"Teddy", {450, 375}}};
  for (const auto& [scene, size] : scenes) {
    const cv::Mat disp = ReadPfm(JoinPath(JoinPath(dir, scene), "disp0GT.pfm"));
    ASSERT_EQ(disp.size(), size) << scene;
    int finite = 0, inf = 0;
    float max_disp = 0;
    for (int r = 0; r < disp.rows; ++r) {
      for (int c = 0; c < disp.cols; ++c) {
        const float d = disp.at<float>(r, c);
        if (std::isinf(d)) {
          ++inf;
        } else {
          ASSERT_TRUE(std::isfinite(d));
          ASSERT_GE(d, 0.0f);
          max_disp = std::max(max_disp, d);
          ++finite;
        }
      }
    }
    EXPECT_GT(inf, 0) << scene;                        // unknown pixels are stored as inf
    EXPECT_GT(finite, static_cast<int>(disp.total() / 2)) << scene;
    EXPECT_LT(max_disp, 200.0f) << scene;              // quarter-size disparities
    EXPECT_GT(max_disp, 10.0f) << scene;
  }
}

TEST(ColmapArray, RoundTripAndLayout) {
  // Planar layout: all of channel 0, then channel 1... each row-major.
  cv::Mat normals(2, 3, CV_32FC3);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) normals.at<cv::Vec3f>(r, c) = cv::Vec3f(r * 3 + c, 10 + r * 3 + c, 20 + r * 3 + c);
  }
  std::stringstream buffer;
  WriteColmapArray(buffer, normals);
  std::vector<float> expected;
  for (int ch = 0; ch < 3; ++ch) {
    for (int i = 0; i < 6; ++i) expected.push_back(ch * 10 + i);
  }
  EXPECT_EQ(buffer.str(), "3&2&3&" + FloatBytes(expected));
  EXPECT_TRUE(BitwiseEqual(ReadColmapArray(buffer, "buffer"), normals));

  const cv::Mat depth = RandomMap(11, 13, 1, 5);
  const std::string dir = testing::CreateTestDir("colmap_array");
  const std::string path = JoinPath(dir, "img.jpg.geometric.bin");
  WriteColmapArray(path, depth);
  EXPECT_TRUE(BitwiseEqual(ReadFloatMap(path), depth));
}

TEST(ColmapArray, BadInput) {
  ExpectDataError([] { ParseBin("2&2&1&" + FloatBytes({1, 2, 3})); }, "truncated");
  ExpectDataError([] { ParseBin("2&2&1&" + FloatBytes({1, 2, 3, 4, 5})); }, "size mismatch");
  ExpectDataError([] { ParseBin("2&2"); }, "truncated");
  ExpectDataError([] { ParseBin("2x2&1&"); }, "bad header");
  ExpectDataError([] { ParseBin("0&2&1&"); }, "bad COLMAP array size");
  ExpectDataError([] { ParseBin("2&2&0&"); }, "channel count");
  ExpectDataError([] { ParseBin("9999999&9999999&3&" + FloatBytes({1})); }, "truncated");
  ExpectDataError([] { ReadFloatMap("/tmp/whatever.exr"); }, "unknown float map extension");
}

}  // namespace
}  // namespace igev::io
