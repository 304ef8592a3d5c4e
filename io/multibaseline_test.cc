#include "io/multibaseline.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "tests/testing.h"

namespace igev::io {
namespace {

void WriteGray(const std::string& path, int rows, int cols, uint8_t value) {
  ASSERT_TRUE(cv::imwrite(path, cv::Mat(rows, cols, CV_8UC1, cv::Scalar(value))));
}

TEST(MultiBaseline, ReadsTheSharedTsukubaRow) {
  IGEV_SHARED_OR_SKIP(dir, "data/middlebury-tsukuba-5view");
  const MultiBaselineSet set = ReadMultiBaselineSet(dir);
  EXPECT_EQ(set.layout, "tsukuba");
  ASSERT_EQ(set.view_paths.size(), 5u);
  EXPECT_NE(set.view_paths[0].find("col1"), std::string::npos);
  EXPECT_NE(set.view_paths[4].find("col5"), std::string::npos);
  EXPECT_EQ(set.reference, 2);  // col3
  EXPECT_EQ(set.image_size, cv::Size(384, 288));
  // Tsukuba's disparities are 5..14 px a step (value / 16); 0 at the unknown border.
  double lo = 0, hi = 0;
  cv::minMaxLoc(set.disparity, &lo, &hi, nullptr, nullptr, set.disparity > 0);
  EXPECT_GE(lo, 4.0);
  EXPECT_LE(hi, 16.0);
  EXPECT_EQ(set.disparity.at<float>(0, 0), 0.0f);
}

TEST(MultiBaseline, ReadsTheMiddlebury2003LayoutAndChecksIt) {
  const std::string dir = testing::CreateTestDir("multibaseline_2003");
  for (int k = 0; k < 9; ++k) WriteGray(JoinPath(dir, "im" + std::to_string(k) + ".png"), 6, 8, 100);
  WriteGray(JoinPath(dir, "disp2.pgm"), 6, 8, 64);  // 4 x (4 steps x 4 px) = 64
  WriteGray(JoinPath(dir, "disp6.pgm"), 6, 8, 32);
  MultiBaselineSet set = ReadMultiBaselineSet(dir);
  EXPECT_EQ(set.layout, "middlebury2003");
  EXPECT_EQ(set.view_paths.size(), 9u);
  EXPECT_EQ(set.reference, 2);
  EXPECT_FLOAT_EQ(set.disparity.at<float>(3, 4), 4.0f);
  MultiBaselineOptions options;
  options.reference = 6;
  set = ReadMultiBaselineSet(dir, options);
  EXPECT_EQ(set.reference, 6);
  EXPECT_FLOAT_EQ(set.disparity.at<float>(0, 0), 2.0f);
  options.reference = 4;
  EXPECT_THROW(ReadMultiBaselineSet(dir, options), DataError) << "no ground truth for view 4";

  // A float ground truth (igev_synth's) holds the disparity per step itself.
  const std::string synth = testing::CreateTestDir("multibaseline_pfm");
  for (int k = 0; k < 3; ++k) WriteGray(JoinPath(synth, "im" + std::to_string(k) + ".png"), 6, 8, 100);
  WritePfm(JoinPath(synth, "disp1.pfm"), cv::Mat(6, 8, CV_32FC1, cv::Scalar(2.5f)));
  set = ReadMultiBaselineSet(synth);
  EXPECT_EQ(set.reference, 1);
  EXPECT_FLOAT_EQ(set.disparity.at<float>(5, 7), 2.5f);

  // A gap in the views, a view of another size, and a missing folder name the file.
  const std::string gap = testing::CreateTestDir("multibaseline_gap");
  WriteGray(JoinPath(gap, "im0.png"), 6, 8, 1);
  WriteGray(JoinPath(gap, "im2.png"), 6, 8, 1);
  WriteGray(JoinPath(gap, "disp0.pgm"), 6, 8, 16);
  EXPECT_THROW(ReadMultiBaselineSet(gap), DataError);
  const std::string sizes = testing::CreateTestDir("multibaseline_sizes");
  WriteGray(JoinPath(sizes, "im0.png"), 6, 8, 1);
  WriteGray(JoinPath(sizes, "im1.png"), 6, 9, 1);
  WriteGray(JoinPath(sizes, "disp0.pgm"), 6, 8, 16);
  try {
    ReadMultiBaselineSet(sizes);
    FAIL() << "a view of another size must be refused";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("im1.png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadMultiBaselineSet(JoinPath(dir, "no_such_set")), DataError);
}

}  // namespace
}  // namespace igev::io
