#include "fusion/consistency.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "io/base/check.h"

namespace igev::fusion {
namespace {

io::MvsnetCamera Camera(double f, double cx, double cy, const Eigen::Vector3d& center) {
  io::MvsnetCamera cam;
  cam.intrinsic << f, 0, cx, 0, f, cy, 0, 0, 1;
  cam.extrinsic.setIdentity();
  cam.extrinsic.topRightCorner<3, 1>() = -center;  // R = I, t = -C
  cam.depth_tokens = {1, 100};
  return cam;
}

TEST(MakeFusionCamera, ScalesIntrinsicsPerAxis) {
  const FusionCamera cam = MakeFusionCamera(Camera(100, 40, 30, Eigen::Vector3d::Zero()), 80, 60, 160, 30);
  EXPECT_DOUBLE_EQ(cam.K(0, 0), 200);
  EXPECT_DOUBLE_EQ(cam.K(0, 2), 80);
  EXPECT_DOUBLE_EQ(cam.K(1, 1), 50);
  EXPECT_DOUBLE_EQ(cam.K(1, 2), 15);
  EXPECT_NEAR((cam.K * cam.K_inv - Eigen::Matrix3d::Identity()).norm(), 0, 1e-5);  // K_inv is float32-rounded
  EXPECT_EQ(cam.width, 160);
  EXPECT_EQ(cam.height, 30);
}

TEST(MakeFusionCamera, RejectsSingularExtrinsic) {
  io::MvsnetCamera cam = Camera(100, 40, 30, Eigen::Vector3d::Zero());
  cam.extrinsic.setZero();
  EXPECT_THROW(MakeFusionCamera(cam, 80, 60, 80, 60), Error);
}

// Fronto-parallel plane at depth z seen by two cameras translated along x so that the source image
// is the reference shifted by exactly `shift` pixels: the round trip is exact where the source
// pixel is inside the image and the sample is the border 0 elsewhere.
TEST(ComputePairGeometry, ConstantDepthIntegerShiftIsExact) {
  const int w = 40, h = 30;
  const double f = 50, z = 10, shift = 3;
  const FusionCamera ref = MakeFusionCamera(Camera(f, 20, 15, Eigen::Vector3d::Zero()), w, h, w, h);
  const FusionCamera src = MakeFusionCamera(Camera(f, 20, 15, Eigen::Vector3d(shift * z / f, 0, 0)), w, h, w, h);
  const cv::Mat depth(h, w, CV_32FC1, cv::Scalar(z));
  PairGeometry geo;
  ComputePairGeometry(depth, ref, depth, src, MakePairTransform(ref, src), 0, h, &geo);
  ASSERT_EQ(geo.dist.size(), static_cast<size_t>(w * h));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t i = y * w + x;
      if (x - shift >= 0) {
        EXPECT_LT(geo.dist[i], 1e-4) << x << "," << y;
        EXPECT_LT(geo.rel[i], 1e-6) << x << "," << y;
        EXPECT_NEAR(geo.depth_reproj[i], z, 1e-5);
      } else {
        // Sampled depth 0: the point collapses onto the source centre, far from the pixel.
        EXPECT_FALSE(geo.rel[i] < 0.5f) << x << "," << y;
      }
    }
  }
}

TEST(ComputePairGeometry, DepthMismatchGivesRelativeError) {
  const int w = 20, h = 10;
  const FusionCamera ref = MakeFusionCamera(Camera(30, 10, 5, Eigen::Vector3d::Zero()), w, h, w, h);
  const FusionCamera src = MakeFusionCamera(Camera(30, 10, 5, Eigen::Vector3d(0, 0, 0)), w, h, w, h);
  const cv::Mat ref_depth(h, w, CV_32FC1, cv::Scalar(10.0f));
  const cv::Mat src_depth(h, w, CV_32FC1, cv::Scalar(11.0f));
  PairGeometry geo;
  ComputePairGeometry(ref_depth, ref, src_depth, src, MakePairTransform(ref, src), 2, 6, &geo);
  ASSERT_EQ(geo.rel.size(), static_cast<size_t>(4 * w));
  for (size_t i = 0; i < geo.rel.size(); ++i) {
    EXPECT_NEAR(geo.rel[i], 0.1f, 1e-6);
    EXPECT_NEAR(geo.depth_reproj[i], 11.0f, 1e-5);
    EXPECT_LT(geo.dist[i], 1e-4);  // same camera: the ray is unchanged
  }
}

TEST(DynamicThresholds, MatchTheAuthorsFormula) {
  const DynamicThresholds t = MakeDynamicThresholds(0.0);
  EXPECT_DOUBLE_EQ(t.pixel[2], 0.5);
  EXPECT_DOUBLE_EQ(t.pixel[10], 2.5);
  EXPECT_EQ(t.depth[2], static_cast<float>(2.0 / 1300.0));
  const DynamicThresholds s = MakeDynamicThresholds(-1.0);
  EXPECT_NEAR(s.pixel[4], 4 / 0.4, 1e-12);
  EXPECT_TRUE(t.Pass(2, 0.49, 0.001f));
  EXPECT_FALSE(t.Pass(2, 0.5, 0.001f));
  EXPECT_FALSE(t.Pass(2, 0.1, 0.002f));
  EXPECT_TRUE(t.Pass(3, 0.1, 0.002f));
}

TEST(DynamicKeep, AtLeastISourcesAtLevelI) {
  const int none = kDynamicMaxLevel + 1;
  {
    const int levels[] = {2, none, none};
    EXPECT_FALSE(DynamicKeep(levels, 3));
  }
  {
    const int levels[] = {2, 2, none};
    EXPECT_TRUE(DynamicKeep(levels, 3));
  }
  {
    const int levels[] = {3, 3, none};
    EXPECT_FALSE(DynamicKeep(levels, 3));
  }
  {
    const int levels[] = {3, 3, 2};
    EXPECT_TRUE(DynamicKeep(levels, 3));
  }
  {
    // One source: range(2, n) with n = 2 is empty, so nothing is ever kept.
    const int levels[] = {2};
    EXPECT_FALSE(DynamicKeep(levels, 1));
  }
  {
    // Level 5 needs 5 sources: with 4 sources it is never reached.
    const int levels[] = {5, 5, 5, 5};
    EXPECT_FALSE(DynamicKeep(levels, 4));
    const int more[] = {5, 5, 5, 5, 5};
    EXPECT_TRUE(DynamicKeep(more, 5));
  }
}

TEST(DynamicGrid, ValuesAreTheBisectionMidpoints) {
  const DynamicGrid grid(-2, 2, 10);
  EXPECT_EQ(grid.steps(), 1024);
  EXPECT_EQ(grid.LogScale(512), 0.0);
  EXPECT_EQ(grid.LogScale(256), -1.0);
  EXPECT_EQ(grid.LogScale(1), -2.0 + 1.0 / 256);
  EXPECT_EQ(grid.LogScale(1023), 2.0 - 1.0 / 256);
  EXPECT_EQ(grid.Thresholds(512).pixel[2], 0.5);
  const DynamicGrid coarse(-1, 3, 3);  // other intervals and round counts work the same way
  EXPECT_EQ(coarse.steps(), 8);
  EXPECT_EQ(coarse.LogScale(4), 1.0);
  EXPECT_EQ(coarse.LogScale(1), -0.5);
}

// CriticalIndex against the brute-force test at every grid value: the pixel is kept exactly for
// k <= CriticalIndex.
TEST(DynamicGrid, CriticalIndexMatchesBruteForceAtEveryGridPoint) {
  const DynamicGrid grid(-2, 2, 10);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> log_dist(-4, 1.5);
  std::uniform_real_distribution<double> log_rel(-7, -1);
  std::uniform_int_distribution<int> num_src(1, 10);
  int kept_somewhere = 0, kept_everywhere = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = num_src(rng);
    double dist[kDynamicMaxSources];
    float rel[kDynamicMaxSources];
    for (int s = 0; s < n; ++s) {
      dist[s] = trial % 17 == 0 && s == 0 ? std::nan("") : std::pow(10.0, log_dist(rng));
      rel[s] = trial % 13 == 0 && s == 1 ? 0.0f : static_cast<float>(std::pow(10.0, log_rel(rng)));
      if (trial % 29 == 0) {  // exactly on a threshold of some grid value
        const DynamicThresholds& t = grid.Thresholds(1 + trial % 1023);
        dist[s] = t.pixel[2 + s % 9];
      }
    }
    const int critical = grid.CriticalIndex(dist, rel, n);
    kept_somewhere += critical > 0;
    kept_everywhere += critical == grid.steps() - 1;
    for (int k = 1; k < grid.steps(); ++k) {
      int levels[kDynamicMaxSources];
      for (int s = 0; s < n; ++s) {
        int level = kDynamicMinLevel;
        while (level <= kDynamicMaxLevel && !grid.Thresholds(k).Pass(level, dist[s], rel[s])) ++level;
        levels[s] = level;
      }
      ASSERT_EQ(DynamicKeep(levels, n), k <= critical) << "trial " << trial << " k " << k << " n " << n;
    }
  }
  // The random cases cover all three regimes.
  EXPECT_GT(kept_somewhere, 100);
  EXPECT_GT(kept_everywhere, 10);
  EXPECT_LT(kept_somewhere, 1990);
}

TEST(NumpyPairwiseSum, SmallIsSequentialAndLargeIsPairwise) {
  const double a[] = {1e16, 1.0, -1e16, 1.0};
  // Sequential: (1e16 + 1) - 1e16 + 1 = 0 + 1 in doubles (1e16 + 1 rounds to 1e16).
  EXPECT_EQ(NumpyPairwiseSum(a, 4), 1.0);
  std::vector<double> v(1000, 0.1);
  double naive = 0;
  for (double x : v) naive += x;
  const double pairwise = NumpyPairwiseSum(v.data(), v.size());
  EXPECT_NEAR(pairwise, 100.0, 1e-12);
  EXPECT_LE(std::abs(pairwise - 100.0), std::abs(naive - 100.0));
  EXPECT_EQ(NumpyPairwiseSum(v.data(), 0), 0.0);
}

}  // namespace
}  // namespace igev::fusion
