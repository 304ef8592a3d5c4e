// The DTU training layout's reader (torch-free): the authors' ground-truth crop, and errors that
// name the folder.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <string>

#include "mvs/training/dtu_dataset.h"

namespace igev::training {
namespace {

TEST(DtuDataset, GroundTruthLayout) {
  // (2W + 320) x (2H + 176) authors' layout: image pixel (x, y) is the 2x2 block at (2(x+80), 2(y+44)).
  const int w = 64, h = 32;
  cv::Mat raw(2 * h + 176, 2 * w + 320, CV_32F, cv::Scalar(0));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) raw(cv::Rect(2 * (x + 80), 2 * (y + 44), 2, 2)).setTo(1000 + y * w + x);
  const cv::Mat out = PrepareGroundTruthMap(raw, w, h, "raw");
  ASSERT_EQ(out.size(), cv::Size(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) ASSERT_EQ(out.at<float>(y, x), 1000 + y * w + x);
  EXPECT_EQ(PrepareGroundTruthMap(out, w, h, "same").data, out.data);
  EXPECT_THROW(PrepareGroundTruthMap(cv::Mat(40, 100, CV_32F), w, h, "bad.pfm"), std::exception);
}

TEST(DtuDataset, MissingFolderNamesIt) {
  DtuTrainOptions o;
  o.root = "/nonexistent/dtu";
  try {
    DtuTrainDataset d(o);
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dtu"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace igev::training
