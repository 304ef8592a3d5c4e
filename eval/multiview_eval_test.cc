#include "eval/multiview_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "eval/sgbm.h"
#include "io/base/file_util.h"
#include "io/image_io.h"
#include "tests/testing.h"

namespace igev::eval {
namespace {

// Returns a fixed map: the ground truth plus an offset.
class OffsetMethod : public MultiViewMethod {
 public:
  explicit OffsetMethod(float offset) : offset_(offset) {}
  std::string name() const override { return "offset"; }
  std::string description() const override { return "ground truth + offset"; }
  cv::Mat Compute(const io::MultiBaselineSet& set, const MultiViewContext&) override {
    cv::Mat out = set.disparity + offset_;
    return out;
  }

 private:
  float offset_;
};

TEST(MultiViewEval, DepthAbsRelOfAKnownError) {
  const cv::Mat gt(2, 2, CV_32FC1, cv::Scalar(4.0f));
  cv::Mat pred(2, 2, CV_32FC1, cv::Scalar(5.0f));  // z = f/5 against f/4: |4/5 - 1| = 0.2
  pred.at<float>(1, 1) = 0;                        // no depth: 1
  EXPECT_NEAR(DepthAbsRel(pred, gt, cv::Mat()), (3 * 0.2 + 1.0) / 4, 1e-9);
  cv::Mat mask(2, 2, CV_8UC1, cv::Scalar(255));
  mask.at<uint8_t>(1, 1) = 0;
  EXPECT_NEAR(DepthAbsRel(pred, gt, mask), 0.2, 1e-9);
}

TEST(MultiViewEval, ScoresTsukubaAndWritesTables) {
  IGEV_SHARED_OR_SKIP(dir, "data/middlebury-tsukuba-5view");
  IGEV_SHARED_OR_SKIP(all_mask, "data/middlebury-v2/tsukuba/all.png");
  MultiViewEvalOptions options;
  options.sets = {dir};
  options.mask_path = all_mask;
  options.out_dir = testing::CreateTestDir("multiview_eval");
  SgbmStereoMethod sgbm(SgbmOptions{}, io::StereoDataset::kMiddlebury2001);
  NearestPairMethod sgbm_pair(&sgbm, "sgbm");
  OffsetMethod exact(0.0f), off(2.5f);
  const MultiViewEvalReport report = RunMultiViewEval(options, {&sgbm_pair, &exact, &off});
  ASSERT_EQ(report.results.size(), 3u);
  for (const auto& r : report.results) ASSERT_TRUE(r.ok) << r.method << ": " << r.error;
  // SGBM on col3/col4 is a good matcher on tsukuba (4.4% bad-2 on the all mask when measured).
  const StereoMetricValues s = ToValues(report.results[0].counts);
  EXPECT_LT(s.bad[1], 8.0);
  EXPECT_LT(s.epe, 1.0);
  EXPECT_GT(s.num_pixels, 80000);
  // The exact answer scores zero; an offset of 2.5 px is bad-2 everywhere.
  EXPECT_EQ(ToValues(report.results[1].counts).bad[0], 0.0);
  EXPECT_EQ(report.results[1].abs_rel, 0.0);
  EXPECT_EQ(ToValues(report.results[2].counts).bad[1], 100.0);
  EXPECT_NEAR(ToValues(report.results[2].counts).epe, 2.5, 1e-5);
  EXPECT_GT(report.results[2].abs_rel, 0.1);
  for (const char* f : {"mvs_eval.md", "mvs_eval.csv", "mvs_eval.json"}) {
    EXPECT_TRUE(FileExists(JoinPath(options.out_dir, f))) << f;
  }
  const std::string set_dir = JoinPath(options.out_dir, "middlebury-tsukuba-5view");
  for (const char* f : {"gt_disp.png", "sgbm_disp.png", "sgbm_error.png", "sgbm_disp.pfm"}) {
    EXPECT_TRUE(FileExists(JoinPath(set_dir, f))) << f;
  }
  std::ifstream in(JoinPath(options.out_dir, "mvs_eval.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["results"].size(), 3u);
  EXPECT_EQ(j["sets"][0]["reference"], 2);
}

TEST(MultiViewEval, MirrorsAReferenceWithoutARightNeighbour) {
  IGEV_SHARED_OR_SKIP(dir, "data/middlebury-tsukuba-5view");
  // col3 matched against col2 through mirroring must agree with col3/col4 for most pixels.
  io::MultiBaselineSet set = io::ReadMultiBaselineSet(dir);
  SgbmStereoMethod sgbm(SgbmOptions{}, io::StereoDataset::kMiddlebury2001);
  NearestPairMethod pair(&sgbm, "sgbm");
  MultiViewContext context;
  const cv::Mat right = pair.Compute(set, context);
  set.view_paths.resize(3);  // col3 is now the rightmost view
  const cv::Mat left = pair.Compute(set, context);
  cv::Mat agree = cv::abs(left - right) < 1.0;
  agree &= set.disparity > 0;
  EXPECT_GT(cv::countNonZero(agree), 0.8 * cv::countNonZero(set.disparity > 0));
}

}  // namespace
}  // namespace igev::eval
