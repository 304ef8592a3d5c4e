#include "eval/cloud_eval.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/point_cloud.h"
#include "tests/testing.h"

namespace igev::eval {
namespace {

// The ground truth: a 10 x 10 grid of spacing 1 on z = 0, row-major (index = 10 y + x).
std::vector<Eigen::Vector3d> Grid() {
  std::vector<Eigen::Vector3d> points;
  for (int y = 0; y < 10; ++y) {
    for (int x = 0; x < 10; ++x) points.emplace_back(x, y, 0);
  }
  return points;
}

// The prediction: rows 0-4 of the grid lifted by 0.3, plus 25 outliers 10 above rows 0-2.
std::vector<Eigen::Vector3d> Prediction() {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 50; ++i) points.push_back(Grid()[i] + Eigen::Vector3d(0, 0, 0.3));
  for (int i = 0; i < 25; ++i) points.push_back(Grid()[i] + Eigen::Vector3d(0, 0, 10));
  return points;
}

CloudEvalOptions Options() {
  CloudEvalOptions options;
  options.thresholds = {0.5, 0.2, 2.0};
  return options;
}

TEST(CloudEval, PrecisionRecallAndMeansMatchTheGeometry) {
  const CloudEvalMetrics m = EvaluateCloud(Prediction(), Grid(), Options());
  EXPECT_EQ(m.num_prediction, 75u);
  EXPECT_EQ(m.num_ground_truth_used, 100u);
  ASSERT_EQ(m.at.size(), 3u);
  // t = 0.5: 50 of the 75 predicted points are 0.3 from the grid, the outliers 10; the 50 grid
  // points of rows 0-4 are 0.3 from the prediction, those of rows 5-9 at least sqrt(1 + 0.09).
  EXPECT_DOUBLE_EQ(m.at[0].threshold, 0.5);
  EXPECT_DOUBLE_EQ(m.at[0].precision, 50.0 / 75);
  EXPECT_DOUBLE_EQ(m.at[0].recall, 0.5);
  EXPECT_NEAR(m.at[0].fscore, 4.0 / 7, 1e-12);
  // t = 0.2: nothing is that close.
  EXPECT_DOUBLE_EQ(m.at[1].precision, 0);
  EXPECT_DOUBLE_EQ(m.at[1].recall, 0);
  EXPECT_DOUBLE_EQ(m.at[1].fscore, 0);
  // t = 2: row 5 (distance sqrt(1.09)) joins the recall; row 6 is sqrt(4.09) away.
  EXPECT_DOUBLE_EQ(m.at[2].recall, 0.6);
  EXPECT_DOUBLE_EQ(m.accuracy_mean, (50 * 0.3 + 25 * 10.0) / 75);
  EXPECT_NEAR(m.accuracy_median, 0.3, 1e-12);
  double completeness = 50 * 0.3;
  for (int row = 5; row < 10; ++row) completeness += 10 * std::sqrt((row - 4) * (row - 4) + 0.09);
  EXPECT_NEAR(m.completeness_mean, completeness / 100, 1e-12);
  // Sorted: 50 x 0.3, then 10 x sqrt(1.09), ...: the median is the mean of the 50th and 51st.
  EXPECT_NEAR(m.completeness_median, (0.3 + std::sqrt(1.09)) / 2, 1e-12);
}

TEST(CloudEval, ThinningRemovesTheWeightOfDuplicates) {
  // Every inlier five times over (jittered by 1e-3): unthinned, the outliers weigh less.
  std::vector<Eigen::Vector3d> dense = Prediction();
  for (int copy = 1; copy < 5; ++copy) {
    for (int i = 0; i < 50; ++i) dense.push_back(Prediction()[i] + Eigen::Vector3d(1e-3 * copy, 0, 0));
  }
  CloudEvalOptions options = Options();
  const CloudEvalMetrics unthinned = EvaluateCloud(dense, Grid(), options);
  EXPECT_DOUBLE_EQ(unthinned.at[0].precision, 250.0 / 275);
  options.resolution = 0.1;
  const CloudEvalMetrics thinned = EvaluateCloud(dense, Grid(), options);
  EXPECT_EQ(thinned.num_prediction, 275u);
  EXPECT_EQ(thinned.num_prediction_used, 75u);
  EXPECT_DOUBLE_EQ(thinned.at[0].precision, 50.0 / 75);
  EXPECT_DOUBLE_EQ(thinned.at[0].recall, 0.5);
}

TEST(CloudEval, BadInputIsRejectedWithItsSource) {
  CloudEvalOptions options = Options();
  EXPECT_THROW(EvaluateCloud({}, Grid(), options, "pred.ply"), DataError);
  std::vector<Eigen::Vector3d> bad = Prediction();
  bad[3].y() = std::numeric_limits<double>::quiet_NaN();
  try {
    EvaluateCloud(Prediction(), bad, options, "pred.ply", "gt.ply");
    ADD_FAILURE() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("gt.ply"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("point 3"), std::string::npos) << e.what();
  }
  options.thresholds = {};
  EXPECT_THROW(EvaluateCloud(Prediction(), Grid(), options), Error);
  options.thresholds = {0.5, -1};
  EXPECT_THROW(EvaluateCloud(Prediction(), Grid(), options), Error);
  options.thresholds = {0.5};
  options.resolution = -0.1;
  EXPECT_THROW(EvaluateCloud(Prediction(), Grid(), options), Error);
}

TEST(CloudEval, FilesAndReport) {
  const std::string dir = testing::CreateTestDir("cloud_eval");
  io::PointCloud pred, gt;
  for (const auto& p : Prediction()) pred.points.push_back(p.cast<float>());
  for (const auto& p : Grid()) gt.points.push_back(p.cast<float>());
  io::WritePointCloudPly(JoinPath(dir, "pred.ply"), pred);
  io::WritePointCloudPly(JoinPath(dir, "gt.ply"), gt);
  const CloudEvalOptions options = Options();
  const CloudEvalMetrics m = EvaluateCloudFiles(JoinPath(dir, "pred.ply"), JoinPath(dir, "gt.ply"), options);
  // float32 storage moves the lifted rows by < 1e-7.
  EXPECT_NEAR(m.at[0].fscore, 4.0 / 7, 1e-6);
  WriteCloudEvalReport(JoinPath(dir, "out"), m, "pred.ply", "gt.ply", options);
  CloudEvalDetails details;
  EvaluateCloudFiles(JoinPath(dir, "pred.ply"), JoinPath(dir, "gt.ply"), options, &details);
  ASSERT_EQ(details.prediction_to_ground_truth.size(), 75u);
  WriteCloudErrorClouds(JoinPath(dir, "out"), details, 2.0);
  const io::PointCloud errors = io::ReadPointCloudPly(JoinPath(dir, "out/pred_error.ply"));
  ASSERT_EQ(errors.size(), 75u);
  ASSERT_TRUE(errors.HasColors());
  // 0.3 of 2.0 -> a light pink (255, 217, 217); the outliers (10) are saturated red.
  EXPECT_EQ(errors.colors[0][0], 255);
  EXPECT_NEAR(errors.colors[0][1], 217, 1);
  EXPECT_EQ(errors.colors[60][1], 0);
  EXPECT_EQ(io::ReadPointCloudPly(JoinPath(dir, "out/gt_error.ply")).size(), 100u);
  std::ifstream in(JoinPath(dir, "out/cloud_eval.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["num_prediction"], 75);
  ASSERT_EQ(j["thresholds"].size(), 3u);
  EXPECT_NEAR(j["thresholds"][0]["fscore"].get<double>(), 4.0 / 7, 1e-6);
  const std::string md = ReadFileText(JoinPath(dir, "out/cloud_eval.md"));
  EXPECT_NE(md.find("| 0.5 | 66.67% | 50.00% | 57.14% |"), std::string::npos) << md;
  try {
    EvaluateCloudFiles(JoinPath(dir, "missing.ply"), JoinPath(dir, "gt.ply"), options);
    ADD_FAILURE() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.ply"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace igev::eval
