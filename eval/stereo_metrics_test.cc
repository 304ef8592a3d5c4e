#include "eval/stereo_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "io/base/check.h"
#include "io/stereo_datasets.h"
#include "tests/testing.h"

namespace igev::eval {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

cv::Mat Row(std::initializer_list<float> values) {
  cv::Mat m(1, static_cast<int>(values.size()), CV_32FC1);
  int i = 0;
  for (float v : values) m.at<float>(0, i++) = v;
  return m;
}

// A 1x8 case worked out by hand (errors 0, 0.5, 1.5, 2.5, 3.5, 4, 6 and one pixel without GT).
struct HandCase {
  cv::Mat gt = Row({10, 10, 10, 10, 10, 100, 100, kNaN});
  cv::Mat pred = Row({10, 10.5f, 11.5f, 7.5f, 13.5f, 104, 106, 50});
};

TEST(StereoMetrics, GroundTruthAgainstItselfIsPerfect) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> disp(0.5f, 180.0f);
  cv::Mat gt(37, 53, CV_32FC1);
  int64_t finite = 0;
  for (int r = 0; r < gt.rows; ++r) {
    for (int c = 0; c < gt.cols; ++c) {
      const bool hole = (r * 7 + c * 3) % 11 == 0;
      gt.at<float>(r, c) = hole ? kNaN : disp(rng);
      finite += hole ? 0 : 1;
    }
  }
  const StereoErrorCounts counts = ComputeStereoErrors(gt, gt, cv::Mat());
  EXPECT_EQ(counts.num_pixels, finite);
  const StereoMetricValues v = ToValues(counts);
  EXPECT_EQ(v.epe, 0.0);
  for (double b : v.bad) EXPECT_EQ(b, 0.0);
  EXPECT_EQ(v.d1_kitti, 0.0);
  EXPECT_EQ(v.d1_3px(), 0.0);
}

TEST(StereoMetrics, PerturbedGroundTruthMatchesHandComputation) {
  HandCase h;
  const StereoErrorCounts counts = ComputeStereoErrors(h.pred, h.gt, cv::Mat());
  ASSERT_EQ(counts.num_pixels, 7);
  EXPECT_DOUBLE_EQ(counts.sum_error, 18.0);
  const StereoMetricValues v = ToValues(counts);
  EXPECT_NEAR(v.epe, 18.0 / 7.0, 1e-12);
  EXPECT_NEAR(v.bad[0], 100.0 * 5 / 7, 1e-9);  // 1.5 2.5 3.5 4 6 > 1
  EXPECT_NEAR(v.bad[1], 100.0 * 4 / 7, 1e-9);  // 2.5 3.5 4 6 > 2
  EXPECT_NEAR(v.bad[2], 100.0 * 3 / 7, 1e-9);  // 3.5 4 6 > 3
  EXPECT_NEAR(v.bad[3], 100.0 * 1 / 7, 1e-9);  // only 6 > 4 (4 is not > 4)
  // KITTI: 3.5 (> 0.5 = 5% of 10) and 6 (> 5 = 5% of 100) are outliers, 4 on gt 100 is not.
  EXPECT_NEAR(v.d1_kitti, 100.0 * 2 / 7, 1e-9);
  EXPECT_NEAR(v.d1_3px(), 100.0 * 3 / 7, 1e-9);
}

TEST(StereoMetrics, MaxDisparityCapMaskAndRegions) {
  HandCase h;
  StereoMetricsOptions capped;
  capped.max_gt_disparity = 50;  // drops the two gt = 100 pixels
  const StereoErrorCounts c = ComputeStereoErrors(h.pred, h.gt, cv::Mat(), capped);
  EXPECT_EQ(c.num_pixels, 5);
  EXPECT_NEAR(ToValues(c).epe, 8.0 / 5.0, 1e-12);

  StereoMetricsOptions uncapped;
  uncapped.max_gt_disparity = 0;
  cv::Mat far_gt = h.gt * 3;  // 30 stays, 300 > 192 is excluded by the default cap, kept without it
  EXPECT_EQ(ComputeStereoErrors(far_gt, far_gt, cv::Mat()).num_pixels, 5);
  EXPECT_EQ(ComputeStereoErrors(far_gt, far_gt, cv::Mat(), uncapped).num_pixels, 7);

  // valid mask keeps pixels 0..5; the non-occlusion mask 2..7 -> noc = 2..5 (errors 1.5 2.5 3.5 4).
  cv::Mat valid = cv::Mat::zeros(1, 8, CV_8UC1), nonocc = cv::Mat::zeros(1, 8, CV_8UC1);
  valid.colRange(0, 6).setTo(255);
  nonocc.colRange(2, 8).setTo(255);
  const StereoImageErrors e = ComputeStereoImageErrors(h.pred, h.gt, valid, nonocc);
  ASSERT_TRUE(e.has_noc);
  EXPECT_EQ(e.all.num_pixels, 6);
  EXPECT_DOUBLE_EQ(e.all.sum_error, 12.0);
  EXPECT_EQ(e.noc.num_pixels, 4);
  EXPECT_DOUBLE_EQ(e.noc.sum_error, 11.5);
  EXPECT_EQ(e.noc.num_bad[1], 3);
  const StereoImageErrors no_mask = ComputeStereoImageErrors(h.pred, h.gt, valid, cv::Mat());
  EXPECT_FALSE(no_mask.has_noc);
  EXPECT_EQ(no_mask.noc.num_pixels, 0);
}

TEST(StereoMetrics, NonFinitePredictionCountsAsWrong) {
  const cv::Mat gt = Row({5, 5, 5, 5});
  const cv::Mat pred = Row({5, kNaN, kInf, 5});
  const StereoErrorCounts c = ComputeStereoErrors(pred, gt, cv::Mat());
  EXPECT_EQ(c.num_pixels, 4);
  EXPECT_EQ(c.num_nonfinite_pred, 2);
  for (int64_t b : c.num_bad) EXPECT_EQ(b, 2);
  EXPECT_EQ(c.num_d1_kitti, 2);
  EXPECT_TRUE(std::isinf(ToValues(c).epe));
}

TEST(StereoMetrics, MeanOfImagesDiffersFromPooled) {
  HandCase h;
  std::vector<StereoErrorCounts> images = {ComputeStereoErrors(h.pred, h.gt, cv::Mat()),
                                           ComputeStereoErrors(Row({20, 25}), Row({20, 20}), cv::Mat()),
                                           ComputeStereoErrors(Row({1}), Row({kNaN}), cv::Mat())};  // empty
  const StereoMetricValues mean = MeanOfImages(images), pooled = Pooled(images);
  EXPECT_EQ(mean.num_images, 2);  // the image without GT is skipped
  EXPECT_EQ(pooled.num_images, 2);
  EXPECT_EQ(mean.num_pixels, 9);
  EXPECT_EQ(pooled.num_pixels, 9);
  EXPECT_NEAR(mean.epe, (18.0 / 7 + 2.5) / 2, 1e-12);
  EXPECT_NEAR(pooled.epe, 23.0 / 9, 1e-12);
  EXPECT_NEAR(mean.bad[3], (100.0 / 7 + 50.0) / 2, 1e-9);
  EXPECT_NEAR(pooled.bad[3], 100.0 * 2 / 9, 1e-9);
  EXPECT_NEAR(mean.d1_kitti, (200.0 / 7 + 50.0) / 2, 1e-9);
  EXPECT_NEAR(pooled.d1_kitti, 100.0 * 3 / 9, 1e-9);
  // No image at all: NaN, not a crash.
  EXPECT_TRUE(std::isnan(MeanOfImages({}).epe));
  EXPECT_TRUE(std::isnan(Pooled({}).bad[1]));
}

TEST(StereoMetrics, ErrorMapAndColours) {
  HandCase h;
  const cv::Mat error = StereoErrorMap(h.pred, h.gt, cv::Mat());
  EXPECT_FLOAT_EQ(error.at<float>(0, 4), 3.5f);
  EXPECT_FLOAT_EQ(error.at<float>(0, 6), 6.0f);
  EXPECT_TRUE(std::isnan(error.at<float>(0, 7)));  // no GT
  const cv::Mat rgb = ColorizeStereoError(error, 5.0f);
  ASSERT_EQ(rgb.type(), CV_8UC3);
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 7), cv::Vec3b(0, 0, 0));
  // 0 px and 6 px (saturated) get different, non-black colours; 6 px equals the 5 px colour.
  EXPECT_NE(rgb.at<cv::Vec3b>(0, 0), rgb.at<cv::Vec3b>(0, 6));
  EXPECT_NE(rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  const cv::Mat five = ColorizeStereoError(Row({5.0f, kInf}), 5.0f);
  EXPECT_EQ(five.at<cv::Vec3b>(0, 0), rgb.at<cv::Vec3b>(0, 6));
  EXPECT_EQ(five.at<cv::Vec3b>(0, 1), rgb.at<cv::Vec3b>(0, 6));
}

TEST(StereoMetrics, BadInputThrows) {
  const cv::Mat gt = Row({1, 2, 3});
  EXPECT_THROW(ComputeStereoErrors(Row({1, 2}), gt, cv::Mat()), Error);  // size mismatch
  cv::Mat as_double;
  gt.convertTo(as_double, CV_64F);
  EXPECT_THROW(ComputeStereoErrors(as_double, gt, cv::Mat()), Error);  // type
  EXPECT_THROW(ComputeStereoErrors(gt, gt, cv::Mat::ones(1, 2, CV_8UC1)), Error);  // mask size
  EXPECT_THROW(ComputeStereoErrors(gt, gt, cv::Mat::ones(1, 3, CV_32FC1)), Error);  // mask type
  EXPECT_THROW(ComputeStereoImageErrors(gt, gt, cv::Mat(), cv::Mat::ones(2, 3, CV_8UC1)), Error);
  EXPECT_THROW(ComputeStereoErrors(cv::Mat(), gt, cv::Mat()), Error);
  StereoMetricsOptions bad;
  bad.d1_rel = -1;
  EXPECT_THROW(ComputeStereoErrors(gt, gt, cv::Mat(), bad), Error);
  try {
    ComputeStereoErrors(Row({1, 2}), gt, cv::Mat());
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("differ in size"), std::string::npos) << e.what();
  }
}

TEST(StereoMetrics, AuthorsProtocolColumns) {
  const auto mb = AuthorsProtocol(StereoBenchmark::kMiddlebury);
  ASSERT_EQ(mb.size(), 2u);
  EXPECT_EQ(mb[0].name, "bad-2");
  EXPECT_EQ(mb[0].region, "noc");
  EXPECT_EQ(mb[0].aggregation, "mean");
  const auto kitti = AuthorsProtocol(StereoBenchmark::kKitti);
  EXPECT_EQ(kitti[1].name, "D1 (>3px)");
  EXPECT_EQ(kitti[1].aggregation, "pooled");
  EXPECT_EQ(AuthorsProtocol(StereoBenchmark::kEth3d)[0].name, "bad-1");
  EXPECT_EQ(AuthorsProtocol(StereoBenchmark::kSceneFlow)[0].name, "EPE");

  HandCase h;
  const StereoMetricValues v = ToValues(ComputeStereoErrors(h.pred, h.gt, cv::Mat()));
  EXPECT_EQ(HeadlineValue("bad-2", v), v.bad[1]);
  EXPECT_EQ(HeadlineValue("D1 (>3px)", v), v.bad[2]);
  EXPECT_EQ(HeadlineValue("D1-KITTI", v), v.d1_kitti);
  EXPECT_EQ(HeadlineValue("EPE", v), v.epe);
  EXPECT_THROW(HeadlineValue("bad-7", v), Error);
}

TEST(StereoMetrics, GroundTruthScoresPerfectAgainstItself) {
  IGEV_SHARED_OR_SKIP(root, "data/middlebury2014-Q");
  const io::StereoSample s = io::LoadStereoSample(io::ListStereoSamples(io::StereoDataset::kMiddlebury2014, root)[1]);
  const StereoImageErrors zero = ComputeStereoImageErrors(s.gt, s.gt, s.valid, s.nonocc);
  EXPECT_EQ(zero.all.num_pixels, cv::countNonZero(s.valid));
  EXPECT_EQ(zero.all.sum_error, 0.0);
  EXPECT_EQ(zero.noc.num_bad[0], 0);
  // GT + 1.5 px everywhere: EPE 1.5, bad-1 100 %, bad-2 0 %.
  const cv::Mat shifted = s.gt + 1.5;
  const StereoMetricValues v = ToValues(ComputeStereoImageErrors(shifted, s.gt, s.valid, s.nonocc).noc);
  EXPECT_NEAR(v.epe, 1.5, 1e-5);
  EXPECT_DOUBLE_EQ(v.bad[0], 100.0);
  EXPECT_DOUBLE_EQ(v.bad[1], 0.0);
}

}  // namespace
}  // namespace igev::eval
