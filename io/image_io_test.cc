#include "io/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/stereo_resample.h"
#include "tests/testing.h"

namespace igev::io {
namespace {

using igev::testing::ExpectDataError;

size_t CountFiles(const std::string& dir) {
  size_t n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) n += entry.is_regular_file();
  return n;
}

TEST(ImageIo, RgbOrderSurvivesWriteAndRead) {
  const std::string dir = testing::CreateTestDir("image_rgb");
  cv::Mat rgb(4, 5, CV_8UC3, cv::Scalar(0, 0, 0));
  rgb.at<cv::Vec3b>(1, 2) = cv::Vec3b(255, 10, 0);  // red in RGB order
  rgb.at<cv::Vec3b>(3, 4) = cv::Vec3b(0, 20, 200);  // blue
  const std::string path = JoinPath(dir, "x.png");
  WriteImageRgb(path, rgb);
  EXPECT_EQ(CountFiles(dir), 1u);
  // OpenCV itself sees BGR on disk.
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  EXPECT_EQ(bgr.at<cv::Vec3b>(1, 2), cv::Vec3b(0, 10, 255));
  const cv::Mat back = ReadImageRgb(path);
  ASSERT_EQ(back.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(back, rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(ReadImageSize(path), cv::Size(5, 4));
}

TEST(ImageIo, GrayReplicatedToRgbAndGrayRead) {
  const std::string dir = testing::CreateTestDir("image_gray");
  cv::Mat gray(3, 3, CV_8UC1);
  for (int i = 0; i < 9; ++i) gray.data[i] = static_cast<uint8_t>(i * 20);
  const std::string path = JoinPath(dir, "g.png");
  WriteImageRaw(path, gray);
  const cv::Mat rgb = ReadImageRgb(path);
  ASSERT_EQ(rgb.type(), CV_8UC3);
  for (int i = 0; i < 9; ++i) {
    const cv::Vec3b px = rgb.at<cv::Vec3b>(i / 3, i % 3);
    EXPECT_EQ(px, cv::Vec3b(i * 20, i * 20, i * 20));
  }
  EXPECT_EQ(cv::norm(ReadImageGray(path), gray, cv::NORM_INF), 0.0);
}

TEST(ImageIo, SixteenBitRoundTrip) {
  const std::string dir = testing::CreateTestDir("image16");
  cv::Mat disp(2, 3, CV_16UC1);
  const uint16_t values[6] = {0, 1, 256, 12345, 40000, 65535};
  for (int i = 0; i < 6; ++i) disp.at<uint16_t>(i / 3, i % 3) = values[i];
  const std::string path = JoinPath(dir, "d.png");
  WriteImageRaw(path, disp);
  const cv::Mat back = ReadImage16(path);
  ASSERT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(back, disp, cv::NORM_INF), 0.0);
  // JPEG cannot hold 16 bits: refused instead of silently truncated.
  EXPECT_THROW(WriteImageRaw(JoinPath(dir, "d.jpg"), disp), Error);
  // An 8-bit file is not a 16-bit disparity.
  WriteImageRaw(JoinPath(dir, "e.png"), cv::Mat(2, 2, CV_8UC1, cv::Scalar(3)));
  ExpectDataError([&] { ReadImage16(JoinPath(dir, "e.png")); }, "16-bit");
}

TEST(ImageIo, BadInput) {
  const std::string dir = testing::CreateTestDir("image_bad");
  ExpectDataError([&] { ReadImageRgb(JoinPath(dir, "missing.png")); }, "missing.png");
  ExpectDataError([&] { ReadImageRgb(dir); }, "directory");
  const std::string garbage = JoinPath(dir, "garbage.png");
  {
    std::ofstream out(garbage);
    out << "this is not a png";
  }
  ExpectDataError([&] { ReadImageRgb(garbage); }, "garbage.png: cannot decode");
  ExpectDataError([&] { ReadImageGray(garbage); }, "cannot decode");
  ExpectDataError([&] { ReadImage16(garbage); }, "cannot decode");
  ExpectDataError([&] { ReadImageSize(garbage); }, "cannot decode");
  // Truncated PNG: the signature and IHDR survive, the pixel data does not.
  const std::string good = JoinPath(dir, "good.png");
  cv::Mat noise(64, 64, CV_8UC3);
  cv::randu(noise, 0, 255);
  WriteImageRgb(good, noise);
  std::string bytes = ReadFileText(good);
  const std::string truncated = JoinPath(dir, "truncated.png");
  {
    std::ofstream out(truncated, std::ios::binary);
    out << bytes.substr(0, bytes.size() / 2);
  }
  ExpectDataError([&] { ReadImageRgb(truncated); }, "truncated.png");
  EXPECT_THROW(WriteImageRgb(JoinPath(dir, "x.png"), cv::Mat(2, 2, CV_8UC1)), Error);
  EXPECT_THROW(WriteImageRgb(JoinPath(dir, "x.unknownext"), noise), DataError);
  EXPECT_EQ(CountFiles(dir), 3u);  // garbage, good, truncated: failed writes left nothing
}

TEST(ImageIo, KittiSixteenBitDisparity) {
  IGEV_SHARED_OR_SKIP(path, "data/kitti2015/training/disp_occ_0/000000_10.png");
  const cv::Mat disp = ReadImage16(path);
  ASSERT_EQ(disp.size(), cv::Size(1242, 375));
  int valid = 0;
  double max_disp = 0;
  for (int r = 0; r < disp.rows; ++r) {
    for (int c = 0; c < disp.cols; ++c) {
      const uint16_t v = disp.at<uint16_t>(r, c);
      if (v == 0) continue;
      ++valid;
      max_disp = std::max(max_disp, v / 256.0);
    }
  }
  // Sparse LiDAR ground truth: a minority of valid pixels, disparities of a few to ~230 px.
  EXPECT_GT(valid, 10000);
  EXPECT_LT(valid, static_cast<int>(disp.total()));
  EXPECT_GT(max_disp, 50.0);
  EXPECT_LT(max_disp, 256.0);
  EXPECT_EQ(ReadImageSize(path), cv::Size(1242, 375));
  // The left image of the same frame is 8-bit RGB.
  IGEV_SHARED_OR_SKIP(left, "data/kitti2015/training/image_2/000000_10.png");
  const cv::Mat image = ReadImageRgb(left);
  EXPECT_EQ(image.size(), disp.size());
  ExpectDataError([&] { ReadImage16(left); }, "16-bit");
}

TEST(ImageIo, MiddleburyPalettePng) {
  IGEV_SHARED_OR_SKIP(dir, "data/middlebury-v2/tsukuba");
  // groundtruth.png is a 4-bit palette PNG with a grey palette: values are disparity * 16.
  const cv::Mat gt = ReadImageGray(JoinPath(dir, "groundtruth.png"));
  ASSERT_EQ(gt.type(), CV_8UC1);
  ASSERT_EQ(gt.size(), cv::Size(384, 288));
  std::set<int> values;
  for (int r = 0; r < gt.rows; ++r) {
    for (int c = 0; c < gt.cols; ++c) values.insert(gt.at<uint8_t>(r, c));
  }
  for (int v : values) EXPECT_EQ(v % 16, 0) << v;  // palette value, not palette index
  EXPECT_GE(values.size(), 5u);
  EXPECT_LE(*values.rbegin(), 16 * 15);  // tsukuba disparities are at most 15
  EXPECT_GT(*values.rbegin(), 16 * 10);
  // The same file read as RGB has three equal channels.
  const cv::Mat rgb = ReadImageRgb(JoinPath(dir, "groundtruth.png"));
  std::vector<cv::Mat> ch;
  cv::split(rgb, ch);
  EXPECT_EQ(cv::norm(ch[0], gt, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(ch[2], gt, cv::NORM_INF), 0.0);
  // nonocc.png is a 1-bit palette mask: 0 or 255 only.
  const cv::Mat mask = ReadImageGray(JoinPath(dir, "nonocc.png"));
  for (int r = 0; r < mask.rows; ++r) {
    for (int c = 0; c < mask.cols; ++c) {
      const int v = mask.at<uint8_t>(r, c);
      ASSERT_TRUE(v == 0 || v == 255) << v;
    }
  }
}

TEST(ImageIo, JpegSizeWithoutDecoding) {
  IGEV_SHARED_OR_SKIP(dir, "fixtures/fusion_dtu_layout/scan/images");
  const std::string path = JoinPath(dir, "00000000.jpg");
  EXPECT_EQ(ReadImageSize(path), cv::Size(160, 128));
  EXPECT_EQ(ReadImageRgb(path).size(), cv::Size(160, 128));
  IGEV_SHARED_OR_SKIP(statue, "data/colmap-small-statue-dense0/images/DSC_5283.jpg");
  EXPECT_EQ(ReadImageSize(statue), ReadImageRgb(statue).size());
}

TEST(ColorizeMap, RangeAndInvalidPixels) {
  cv::Mat map(1, 5, CV_32FC1);
  map.at<float>(0, 0) = 1.0f;                                       // lo
  map.at<float>(0, 1) = 3.0f;                                       // hi
  map.at<float>(0, 2) = std::numeric_limits<float>::quiet_NaN();    // invalid
  map.at<float>(0, 3) = -1.0f;                                      // invalid (non-positive)
  map.at<float>(0, 4) = 10.0f;                                      // clamped to hi
  const cv::Mat color = ColorizeMap(map, 1.0f, 3.0f);
  ASSERT_EQ(color.type(), CV_8UC3);
  ASSERT_EQ(color.size(), map.size());
  cv::Mat ends(1, 2, CV_8UC1);
  ends.at<uint8_t>(0, 0) = 0;
  ends.at<uint8_t>(0, 1) = 255;
  cv::Mat turbo_bgr;
  cv::applyColorMap(ends, turbo_bgr, cv::COLORMAP_TURBO);
  auto rgb_of = [&](int i) {
    const cv::Vec3b b = turbo_bgr.at<cv::Vec3b>(0, i);
    return cv::Vec3b(b[2], b[1], b[0]);
  };
  EXPECT_EQ(color.at<cv::Vec3b>(0, 0), rgb_of(0));
  EXPECT_EQ(color.at<cv::Vec3b>(0, 1), rgb_of(1));
  EXPECT_EQ(color.at<cv::Vec3b>(0, 2), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(color.at<cv::Vec3b>(0, 3), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(color.at<cv::Vec3b>(0, 4), rgb_of(1));
  // Signed maps (e.g. errors) keep negative values when asked.
  const cv::Mat signed_color = ColorizeMap(map, -1.0f, 3.0f, /*invalid_nonpositive=*/false);
  EXPECT_EQ(signed_color.at<cv::Vec3b>(0, 3), rgb_of(0));
}

TEST(ColorizeMap, AutomaticRange) {
  cv::Mat map(10, 10, CV_32FC1);
  for (int i = 0; i < 100; ++i) map.at<float>(i / 10, i % 10) = 1.0f + i;
  map.at<float>(0, 0) = 0.0f;  // invalid
  const cv::Mat color = ColorizeMap(map);
  EXPECT_EQ(color.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(color.at<cv::Vec3b>(5, 5), color.at<cv::Vec3b>(9, 9));
  // All invalid: black image, no crash.
  EXPECT_EQ(cv::countNonZero(ColorizeMap(cv::Mat(3, 3, CV_32FC1, cv::Scalar(0))).reshape(1)), 0);
  EXPECT_THROW(ColorizeMap(cv::Mat(2, 2, CV_32FC3)), Error);
}

TEST(StereoResample, SizesRoundAndDisparitiesScaleWithTheWidthRatio) {
  EXPECT_EQ(ScaledImageSize(cv::Size(640, 480), 0.5), cv::Size(320, 240));
  EXPECT_EQ(ScaledImageSize(cv::Size(7, 5), 0.5), cv::Size(4, 3));  // 3.5 and 2.5 round away from 0
  EXPECT_EQ(ScaledImageSize(cv::Size(3, 3), 0.1), cv::Size(1, 1));
  EXPECT_THROW(ScaledImageSize(cv::Size(3, 3), 0), Error);
  // A constant disparity of 5 at 4 columns, back at 7 columns: 5 * 7 / 4 everywhere.
  const cv::Mat back = ResizeDisparity(cv::Mat(3, 4, CV_32FC1, cv::Scalar(5.0f)), cv::Size(7, 5));
  ASSERT_EQ(back.size(), cv::Size(7, 5));
  ASSERT_EQ(back.type(), CV_32FC1);
  double lo = 0, hi = 0;
  cv::minMaxLoc(back, &lo, &hi);
  EXPECT_NEAR(lo, 8.75, 1e-5);
  EXPECT_NEAR(hi, 8.75, 1e-5);
  EXPECT_THROW(ResizeDisparity(cv::Mat(3, 4, CV_8UC1), cv::Size(7, 5)), Error);
  cv::Mat a(6, 8, CV_8UC3, cv::Scalar::all(9)), b(6, 9, CV_8UC3), sa, sb;
  EXPECT_THROW(ResizeStereoPair(a, b, 2, &sa, &sb), Error);
  ResizeStereoPair(a, a, 1.5, &sa, &sb);
  EXPECT_EQ(sa.size(), cv::Size(12, 9));
  EXPECT_EQ(sb.size(), cv::Size(12, 9));
}

}  // namespace
}  // namespace igev::io
