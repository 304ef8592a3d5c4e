// Torch-free pieces of the training loop: the one-cycle schedule against values computed with
// PyTorch's OneCycleLR formula, the deterministic RNG, ColorJitter, the logs.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <set>

#include "io/base/file_util.h"
#include "training/augment.h"
#include "training/random.h"
#include "training/schedule.h"
#include "training/train_log.h"
#include "tests/testing.h"

namespace igev::training {
namespace {

TEST(OneCycle, AuthorsMvsPerEpochBug) {
  // ../shared/docs/igev_reference.md section 9: 4,516 iterations x 32 epochs + 100 = 144,612 total
  // steps, stepped per epoch: 8e-6 at the start, about 1.21e-5 in epoch 32.
  OneCycleOptions o;
  o.total_steps = 4516 * 32 + 100;
  const OneCycleLR s(o);
  EXPECT_DOUBLE_EQ(s.LearningRate(0), 8e-6);
  const double lr = ScheduledLearningRate(s, LrScheduleMode::kPerEpoch, 31 * 4516 + 7, 4516);
  EXPECT_NEAR(lr, 8e-6 + (2e-4 - 8e-6) * 31 / (0.01 * 144612 - 1), 1e-15);
  EXPECT_NEAR(lr, 1.21e-5, 0.01e-5);
}

TEST(OneCycle, StereoPerStep) {
  OneCycleOptions o;
  o.total_steps = 200000 + 100;
  const OneCycleLR s(o);
  // Phase 1 ends at 0.01 * 200100 - 1 = 2000: the peak.
  EXPECT_DOUBLE_EQ(s.LearningRate(2000), 2e-4);
  EXPECT_NEAR(s.LearningRate(1000), 8e-6 + (2e-4 - 8e-6) * 0.5, 1e-15);
  // Linear decay to max / 25 / 1e4 at total - 1.
  EXPECT_NEAR(s.LearningRate(200099), 8e-10, 1e-18);
  EXPECT_NEAR(s.LearningRate(200000), 8e-10 + (2e-4 - 8e-10) * 99.0 / 198099.0, 1e-15);
  EXPECT_DOUBLE_EQ(s.LearningRate(999999), s.LearningRate(200099));
  EXPECT_DOUBLE_EQ(ScheduledLearningRate(s, LrScheduleMode::kConstant, 5, 1), 2e-4);
  EXPECT_EQ(ParseLrScheduleMode("epoch"), LrScheduleMode::kPerEpoch);
  EXPECT_THROW(ParseLrScheduleMode("cosine"), std::exception);
}

TEST(Rng, DeterministicAndDistinct) {
  Rng a = Rng::For(7, 3, 1), b = Rng::For(7, 3, 1), c = Rng::For(7, 3, 2);
  EXPECT_EQ(a.Next(), b.Next());
  EXPECT_NE(Rng::For(7, 3, 1).Next(), c.Next());
  Rng r(1);
  for (int t = 0; t < 100; ++t) {
    const std::vector<int> s = r.Sample(10, 4);
    ASSERT_EQ(s.size(), 4u);
    EXPECT_EQ(std::set<int>(s.begin(), s.end()).size(), 4u);
    for (int v : s) EXPECT_TRUE(v >= 0 && v < 10);
    const int64_t i = r.Int(-2, 3);
    EXPECT_TRUE(i >= -2 && i < 3);
  }
  const std::vector<int64_t> p = r.Permutation(50);
  EXPECT_EQ(std::set<int64_t>(p.begin(), p.end()).size(), 50u);
}

TEST(ColorJitter, FactorsAndPil) {
  cv::Mat img(4, 4, CV_8UC3);
  cv::randu(img, 0, 256);
  ColorJitterDraw identity;
  identity.order = {0, 1};
  cv::Mat copy = img.clone();
  ApplyColorJitter(identity, copy);
  EXPECT_EQ(cv::norm(copy, img, cv::NORM_INF), 0);
  // Contrast 0 gives the rounded grey mean everywhere; brightness 0.5 halves (truncating).
  ColorJitterDraw flat;
  flat.order = {1};
  flat.contrast = 0;
  copy = img.clone();
  ApplyColorJitter(flat, copy);
  double mean = 0;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      mean += (19595 * p[0] + 38470 * p[1] + 7471 * p[2] + 0x8000) >> 16;
    }
  const int m = static_cast<int>(mean / 16 + 0.5);
  EXPECT_EQ(copy.at<cv::Vec3b>(2, 3), cv::Vec3b(m, m, m));
  ColorJitterDraw half;
  half.order = {0};
  half.brightness = 0.5;
  copy = img.clone();
  ApplyColorJitter(half, copy);
  EXPECT_EQ(copy.at<cv::Vec3b>(1, 1)[2], img.at<cv::Vec3b>(1, 1)[2] / 2);
  // Draws stay in their ranges.
  Rng rng(3);
  for (int t = 0; t < 50; ++t) {
    const ColorJitterDraw d = DrawColorJitter(MvsColorJitter(), rng);
    EXPECT_EQ(d.order.size(), 2u);
    EXPECT_TRUE(d.brightness >= 0.5 && d.brightness <= 1.5);
    EXPECT_TRUE(d.contrast >= 0.5 && d.contrast <= 1.5);
  }
}

TEST(TrainLog, ResumeDropsLaterRowsAndPlots) {
  const std::string dir = testing::CreateTestDir("train_log");
  {
    TrainLog log(dir, 0, "abs_rel", "abs_rel", "within_1pct");
    for (int s = 1; s <= 20; ++s) log.Add(StepRecord{s, 1.0 / s, 0.1, 1e-4, 2.0, 1.0, 1.0 * s});
    log.Add(ValRecord{10, 0.05, 0.3, 2.0});
    log.Add(ValRecord{20, 0.04, 0.4, 2.0});
    log.Flush();
  }
  TrainLog resumed(dir, 15, "abs_rel", "abs_rel", "within_1pct");
  EXPECT_EQ(resumed.steps().size(), 15u);
  ASSERT_EQ(resumed.validations().size(), 1u);
  EXPECT_NEAR(resumed.steps().back().loss, 1.0 / 15, 1e-8);  // 8 significant digits in the CSV
  const cv::Mat png = cv::imread(JoinPath(dir, "curves.png"));
  EXPECT_FALSE(png.empty());
}

}  // namespace
}  // namespace igev::training
