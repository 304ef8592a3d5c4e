#include "eval/depth_map_eval.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "tests/testing.h"

namespace igev::eval {
namespace {

// 10 x 10 ground truth of depth 10; the top row (10 pixels) has none.
cv::Mat GroundTruth() {
  cv::Mat gt(10, 10, CV_32FC1, cv::Scalar(10.0f));
  gt.row(0).setTo(0.0f);
  return gt;
}

// Of the 90 pixels with ground truth: 40 exact, 30 off by 2% (10.2), 10 off by 10% (11), 10 with no
// prediction (0). Confidence 1 on the exact and the 2% rows, 0 elsewhere.
void Prediction(cv::Mat* depth, cv::Mat* confidence) {
  *depth = cv::Mat(10, 10, CV_32FC1, cv::Scalar(10.0f));
  *confidence = cv::Mat(10, 10, CV_32FC1, cv::Scalar(1.0f));
  depth->rowRange(5, 8).setTo(10.2f);
  depth->row(8).setTo(11.0f);
  depth->row(9).setTo(0.0f);
  confidence->rowRange(8, 10).setTo(0.0f);
}

DepthMapEvalOptions Options() {
  DepthMapEvalOptions options;
  options.relative_thresholds = {0.01, 0.05};
  options.min_confidence = 0.5;
  return options;
}

TEST(DepthMapEval, ScoresOneViewOnItsGroundTruthPixels) {
  cv::Mat depth, confidence;
  Prediction(&depth, &confidence);
  cv::Mat error;
  const DepthMapScore s = ScoreDepthMap("v", depth, GroundTruth(), confidence, Options(), &error);
  EXPECT_EQ(s.num_ground_truth, 90u);
  EXPECT_EQ(s.num_predicted, 80u);
  // (30 * 0.02 + 10 * 0.1 + 10 * 1) / 90: a missing prediction counts 1.
  EXPECT_NEAR(s.abs_rel, (30 * 0.02 + 10 * 0.1 + 10) / 90.0, 1e-6);
  ASSERT_EQ(s.within.size(), 2u);
  EXPECT_NEAR(s.within[0], 40 / 90.0, 1e-9);
  EXPECT_NEAR(s.within[1], 70 / 90.0, 1e-9);
  // Confidence keeps the exact and the 2% pixels (70 of 90).
  EXPECT_EQ(s.num_confident, 70u);
  ASSERT_EQ(s.confident_within.size(), 2u);
  EXPECT_NEAR(s.confident_within[0], 40 / 70.0, 1e-9);
  EXPECT_NEAR(s.confident_within[1], 1.0, 1e-9);
  // The error map: NaN without ground truth, +inf without prediction, the relative error elsewhere.
  EXPECT_TRUE(std::isnan(error.at<float>(0, 3)));
  EXPECT_TRUE(std::isinf(error.at<float>(9, 3)));
  EXPECT_NEAR(error.at<float>(6, 3), 0.02f, 1e-6);
}

TEST(DepthMapEval, PredictionOfAWorkingSizeIsResizedByNearestNeighbour) {
  // A half-size prediction whose left half is exact and right half 10% off: nearest-neighbour
  // upsampling keeps the two halves apart (bilinear would blend the middle columns).
  cv::Mat small(5, 5, CV_32FC1, cv::Scalar(10.0f));
  small.colRange(3, 5).setTo(11.0f);
  cv::Mat gt(10, 10, CV_32FC1, cv::Scalar(10.0f));
  DepthMapEvalOptions options;
  options.relative_thresholds = {0.01};
  const DepthMapScore s = ScoreDepthMap("v", small, gt, cv::Mat(), options);
  EXPECT_EQ(s.num_ground_truth, 100u);
  EXPECT_NEAR(s.within[0], 0.6, 1e-9);  // columns 0-5 come from the exact small columns 0-2
  EXPECT_TRUE(s.confident_within.empty());
}

TEST(DepthMapEval, FoldersGiveTablesMapsAndAPooledRow) {
  const std::string dir = testing::CreateTestDir("depth_map_eval_folders");
  for (const char* sub : {"pred", "gt", "conf"}) CreateDirs(JoinPath(dir, sub));
  cv::Mat depth, confidence;
  Prediction(&depth, &confidence);
  io::WritePfm(JoinPath(dir, "pred/00000000.pfm"), depth);
  io::WritePfm(JoinPath(dir, "conf/00000000.pfm"), confidence);
  io::WritePfm(JoinPath(dir, "gt/00000000.pfm"), GroundTruth());
  // A second view, exact everywhere.
  const cv::Mat exact(10, 10, CV_32FC1, cv::Scalar(5.0f));
  io::WritePfm(JoinPath(dir, "pred/00000001.pfm"), exact);
  io::WritePfm(JoinPath(dir, "conf/00000001.pfm"), cv::Mat(10, 10, CV_32FC1, cv::Scalar(1.0f)));
  io::WritePfm(JoinPath(dir, "gt/00000001.pfm"), exact);
  const std::string out = JoinPath(dir, "out");
  const DepthMapEvalReport report = EvaluateDepthMapFolders(JoinPath(dir, "pred"), JoinPath(dir, "gt"),
                                                            JoinPath(dir, "conf"), Options(), out);
  ASSERT_EQ(report.views.size(), 2u);
  EXPECT_EQ(report.views[1].name, "00000001");
  EXPECT_EQ(report.pooled.num_ground_truth, 190u);
  EXPECT_NEAR(report.pooled.within[0], (40 + 100) / 190.0, 1e-9);
  EXPECT_NEAR(report.pooled.confident_within[0], (40 + 100) / 170.0, 1e-9);
  for (const char* f : {"depth_eval.md", "depth_eval.csv", "depth_eval.json", "error/00000000.png"}) {
    EXPECT_TRUE(FileExists(JoinPath(out, f))) << f;
  }
  const nlohmann::json j = nlohmann::json::parse(ReadFileText(JoinPath(out, "depth_eval.json")));
  EXPECT_EQ(j["views"].size(), 2u);
  EXPECT_EQ(j["pooled"]["ground_truth_pixels"], 190);
  EXPECT_NEAR(j["pooled"]["within"]["5%"].get<double>(), (70 + 100) / 190.0, 1e-9);
  const cv::Mat map = io::ReadImageRgb(JoinPath(out, "error/00000000.png"));
  EXPECT_EQ(map.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));  // no ground truth: black
  EXPECT_NE(map.at<cv::Vec3b>(9, 0), cv::Vec3b(0, 0, 0));  // no prediction: the saturated colour
}

TEST(DepthMapEval, MissingPredictionNamesTheFile) {
  const std::string dir = testing::CreateTestDir("depth_map_eval_missing");
  CreateDirs(JoinPath(dir, "gt"));
  CreateDirs(JoinPath(dir, "pred"));
  io::WritePfm(JoinPath(dir, "gt/00000007.pfm"), GroundTruth());
  DepthMapEvalOptions options;
  testing::ExpectDataErrorFrom(
      [&] { EvaluateDepthMapFolders(JoinPath(dir, "pred"), JoinPath(dir, "gt"), "", options, ""); },
      JoinPath(dir, "pred/00000007.pfm"), "missing prediction");
  testing::ExpectDataError([&] { EvaluateDepthMapFolders(JoinPath(dir, "pred"), JoinPath(dir, "none"), "", options, ""); },
                           "does not exist");
}

}  // namespace
}  // namespace igev::eval
