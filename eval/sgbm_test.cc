#include "eval/sgbm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include <opencv2/imgproc.hpp>

#include "io/stereo_datasets.h"
#include "eval/stereo_metrics.h"
#include "io/base/check.h"
#include "io/image_io.h"
#include "tests/testing.h"

namespace igev::eval {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

cv::Mat Row(std::initializer_list<float> values) {
  cv::Mat m(1, static_cast<int>(values.size()), CV_32FC1);
  int i = 0;
  for (float v : values) m.at<float>(0, i++) = v;
  return m;
}

TEST(Sgbm, BackgroundFillTakesTheFartherNeighbour) {
  cv::Mat d = Row({kNaN, 5, kNaN, kNaN, 3, kNaN, 8, kNaN});
  FillInvalidBackground(&d);
  const float expected[] = {5, 5, 3, 3, 3, 3, 8, 8};  // borders extend, inner runs take the min
  for (int i = 0; i < 8; ++i) EXPECT_EQ(d.at<float>(0, i), expected[i]) << i;

  // A row without any valid pixel copies the nearest filled row.
  cv::Mat two(3, 3, CV_32FC1, cv::Scalar(kNaN));
  two.at<float>(2, 1) = 7;
  FillInvalidBackground(&two);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(two.at<float>(r, c), 7.0f);
  }
  cv::Mat none(2, 2, CV_32FC1, cv::Scalar(kNaN));
  FillInvalidBackground(&none);
  EXPECT_EQ(cv::countNonZero(none), 0);
  cv::Mat wrong(2, 2, CV_8UC1);
  EXPECT_THROW(FillInvalidBackground(&wrong), Error);
}

TEST(Sgbm, NumDisparitiesRoundsUpToSixteen) {
  SgbmOptions o;
  EXPECT_EQ(SgbmNumDisparities(14, o), 16);   // tsukuba: 0..14 -> 15 levels
  EXPECT_EQ(SgbmNumDisparities(63, o), 64);
  EXPECT_EQ(SgbmNumDisparities(64, o), 80);
  EXPECT_EQ(SgbmNumDisparities(72, o), 80);   // Middlebury 2014-Q Adirondack ndisp 73
  EXPECT_EQ(SgbmNumDisparities(191, o), 192);
  EXPECT_THROW(SgbmNumDisparities(0, o), Error);
  o.num_disparities = 96;
  EXPECT_EQ(SgbmNumDisparities(14, o), 96);
  o.num_disparities = 50;
  EXPECT_THROW(o.Check(), Error);
  SgbmOptions even;
  even.block_size = 4;
  EXPECT_THROW(SgbmMatcher{even}, Error);
  EXPECT_EQ(ParseSgbmMode("3way"), SgbmMode::kSgbm3Way);
  EXPECT_THROW(ParseSgbmMode("bm"), Error);
}

TEST(Sgbm, RecoversAConstantShift) {
  // Random texture shifted by 7 px: disparity 7 wherever it is observable.
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> value(0, 255);
  cv::Mat base(60, 160, CV_8UC3);
  for (int r = 0; r < base.rows; ++r) {
    for (int c = 0; c < base.cols; ++c) base.at<cv::Vec3b>(r, c) = cv::Vec3b(value(rng), value(rng), value(rng));
  }
  cv::GaussianBlur(base, base, cv::Size(3, 3), 0.7);
  const int shift = 7;
  // l(x) = base(x), r(x) = base(x + 7), so l(x) = r(x - 7): disparity +7.
  const cv::Mat l = base.colRange(0, 120).clone(), r = base.colRange(shift, 120 + shift).clone();
  SgbmMatcher matcher;
  const cv::Mat d = matcher.Match(l, r, 31);
  ASSERT_EQ(d.type(), CV_32FC1);
  ASSERT_EQ(d.size(), l.size());
  EXPECT_EQ(cv::countNonZero(d != d), 0);  // dense: no NaN left
  cv::Mat gt(d.size(), CV_32FC1, cv::Scalar(static_cast<float>(shift)));
  gt.colRange(0, 40).setTo(kNaN);  // the left border SGBM cannot match (x < numDisparities)
  const StereoMetricValues v = ToValues(ComputeStereoErrors(d, gt, cv::Mat()));
  EXPECT_LT(v.bad[0], 2.0) << "EPE " << v.epe;

  // At input_scale 2 the shift is 14 px at the matching size: the disparity must come back as 7 at the
  // input size (resized and divided by 2), with numDisparities scaled alike.
  SgbmOptions doubled;
  doubled.input_scale = 2;
  const cv::Mat d2 = SgbmMatcher(doubled).Match(l, r, 31);
  ASSERT_EQ(d2.size(), l.size());
  const StereoMetricValues v2 = ToValues(ComputeStereoErrors(d2, gt, cv::Mat()));
  EXPECT_LT(v2.bad[0], 2.0) << "EPE " << v2.epe;
  doubled.input_scale = 0;
  EXPECT_THROW(SgbmMatcher{doubled}, Error);
}

TEST(Sgbm, BadInputThrows) {
  SgbmMatcher matcher;
  const cv::Mat a(20, 30, CV_8UC3, cv::Scalar::all(10)), b(20, 31, CV_8UC3, cv::Scalar::all(10));
  EXPECT_THROW(matcher.Match(a, b, 15), Error);
  EXPECT_THROW(matcher.Match(a, cv::Mat(20, 30, CV_8UC1, cv::Scalar(0)), 15), Error);
  EXPECT_THROW(matcher.Match(cv::Mat(), a, 15), Error);
  EXPECT_THROW(matcher.Match(a, a, 0), Error);  // no disparity bound
}

// On a real Middlebury 2014 quarter-size pair, SGBM must be far better than chance. The tuned
// configuration scores 6.4 % bad-2 (non-occluded) on Teddy; a uniform random guess in [0, ndisp)
// scores about 94 %.
TEST(Sgbm, MiddleburyTeddyBad2Bound) {
  IGEV_SHARED_OR_SKIP(root, "data/middlebury2014-Q");
  io::StereoSampleInfo info;
  for (const auto& i : io::ListStereoSamples(io::StereoDataset::kMiddlebury2014, root)) {
    if (i.name == "Teddy") info = i;
  }
  ASSERT_EQ(info.name, "Teddy");
  const io::StereoSample sample = io::LoadStereoSample(info);
  const cv::Mat left = io::ReadImageRgb(info.left_path), right = io::ReadImageRgb(info.right_path);
  SgbmMatcher matcher;
  const cv::Mat d = matcher.Match(left, right, info.max_disparity);
  EXPECT_GT(matcher.last_valid_fraction(), 0.6);
  EXPECT_EQ(cv::countNonZero(d != d), 0);
  const StereoImageErrors e = ComputeStereoImageErrors(d, sample.gt, sample.valid, sample.nonocc);
  const StereoMetricValues noc = ToValues(e.noc), all = ToValues(e.all);
  EXPECT_LT(noc.bad[1], 10.0);
  EXPECT_LT(noc.epe, 1.5);
  EXPECT_LT(all.bad[1], 20.0);

  cv::Mat random(d.size(), CV_32FC1);
  cv::randu(random, 0.0, info.max_disparity + 1);
  const StereoMetricValues chance = ToValues(ComputeStereoImageErrors(random, sample.gt, sample.valid, sample.nonocc).noc);
  EXPECT_GT(chance.bad[1], 80.0);

  // Without the fill the holes count as wrong, so the dense output must be better.
  SgbmOptions holes;
  holes.fill_invalid = false;
  const cv::Mat sparse = SgbmMatcher(holes).Match(left, right, info.max_disparity);
  EXPECT_GT(cv::countNonZero(sparse != sparse), 0);
  EXPECT_GT(ToValues(ComputeStereoImageErrors(sparse, sample.gt, sample.valid, sample.nonocc).noc).bad[1], noc.bad[1]);
}

}  // namespace
}  // namespace igev::eval
