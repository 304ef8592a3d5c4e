// IGEV-MVS pieces on synthetic data: depth sampling, warping geometry, the fused correlation
// against the grid_sample reference, view weights and the 1-D lookups.
#include <torch/torch.h>

#include "io/base/check.h"
#include "mvs/igev_mvs.h"
#include "mvs/mvs_modules.h"
#include "tests/testing.h"
#include "tests/parity_testing.h"

namespace igev::mvs {
namespace {

using igev::testing::MaxAbsDiff;

// A pinhole pair at 1/4 resolution: K with f = 40, centre (w/2, h/2); the source is translated
// along x by `baseline` and slightly rotated.
std::pair<torch::Tensor, torch::Tensor> StereoPair(int64_t h, int64_t w, double baseline, double yaw) {
  torch::Tensor k = torch::eye(4, torch::kFloat64);
  k[0][0] = 40.0;
  k[1][1] = 40.0;
  k[0][2] = w / 2.0;
  k[1][2] = h / 2.0;
  torch::Tensor e = torch::eye(4, torch::kFloat64);
  e[0][0] = std::cos(yaw);
  e[0][2] = std::sin(yaw);
  e[2][0] = -std::sin(yaw);
  e[2][2] = std::cos(yaw);
  e[0][3] = -baseline;
  return {torch::matmul(k, torch::eye(4, torch::kFloat64)).unsqueeze(0), torch::matmul(k, e).unsqueeze(0)};
}

TEST(DepthInitialization, EvenlySpacedInInverseDepth) {
  const torch::Tensor inv_min = torch::tensor({1.f / 2.f, 1.f / 10.f}).view({2, 1, 1, 1});
  const torch::Tensor inv_max = torch::tensor({1.f / 4.f, 1.f / 20.f}).view({2, 1, 1, 1});
  const torch::Tensor d = DepthInitialization(inv_min, inv_max, 64, 3, 5);
  ASSERT_EQ(d.sizes(), torch::IntArrayRef({2, 64, 3, 5}));
  EXPECT_NEAR(d[0][0][1][2].item<float>(), 4.f, 1e-5);    // index 0 = depth_max
  EXPECT_NEAR(d[0][63][0][0].item<float>(), 2.f, 1e-5);   // index 63 = depth_min
  EXPECT_NEAR(d[1][21][2][4].item<float>(), 1.f / (0.05f + 21.f / 63.f * 0.05f), 1e-4);
}

TEST(Warping, IdentityViewsSampleTheSamePixel) {
  // src == ref camera: every depth maps a pixel to itself, so the warped volume is the feature.
  const int64_t h = 8, w = 12;
  const auto [ref, src] = StereoPair(h, w, 0.0, 0.0);
  const torch::Tensor rel = RelativeProjection(src, ref);
  EXPECT_LT(MaxAbsDiff(rel, torch::eye(4).unsqueeze(0)), 1e-6);
  const torch::Tensor feat = torch::randn({1, 5, h, w});
  const torch::Tensor depth = torch::linspace(1, 3, 4).view({1, 4, 1, 1}).expand({1, 4, h, w});
  const torch::Tensor warped = DifferentiableWarping(feat, rel, depth);
  ASSERT_EQ(warped.sizes(), torch::IntArrayRef({1, 5, 4, h, w}));
  for (int d = 0; d < 4; ++d) EXPECT_LT(MaxAbsDiff(warped.select(2, d), feat), 1e-5);
  // Points behind the camera sample outside (zeros).
  EXPECT_LT(DifferentiableWarping(feat, rel, -depth).abs().max().item<float>(), 1e-7);
}

TEST(Warping, TranslationShiftsByDisparity) {
  // Pure x translation b at depth z shifts by f·b/z pixels to the left in the source.
  const int64_t h = 8, w = 32;
  const auto [ref, src] = StereoPair(h, w, 0.5, 0.0);
  const torch::Tensor rel = RelativeProjection(src, ref);
  const torch::Tensor grid = WarpingGrid(rel, torch::full({1, 1, h, w}, 10.f), h, w);  // shift 40·0.5/10 = 2 px
  const float x_src = (grid[0][0][3][7][0].item<float>() + 1) * (w - 1) / 2.f;
  const float y_src = (grid[0][0][3][7][1].item<float>() + 1) * (h - 1) / 2.f;
  EXPECT_NEAR(x_src, 5.f, 1e-4);
  EXPECT_NEAR(y_src, 3.f, 1e-4);
}

TEST(Correlation, FusedKernelMatchesGridSampleReference) {
  const int64_t h = 16, w = 20, c = 48, d = 64;
  const auto [ref_p, src_p] = StereoPair(h, w, 0.3, 0.05);
  const torch::Tensor rel = RelativeProjection(src_p, ref_p);
  auto normalise = [](torch::Tensor x) { return x / x.norm(2, {1}, true); };
  const torch::Tensor ref = normalise(torch::randn({1, c, h, w}));
  const torch::Tensor src = normalise(torch::randn({1, c, h, w}));
  const torch::Tensor depth = DepthInitialization(torch::full({1, 1, 1, 1}, 1.f / 2.f), torch::full({1, 1, 1, 1}, 1.f / 30.f), d, h, w);
  torch::NoGradGuard no_grad;
  const torch::Tensor expected = GroupCorrelationReference(ref, src, rel, depth);
  ASSERT_EQ(expected.sizes(), torch::IntArrayRef({1, 1, d, h, w}));
  EXPECT_GT(expected.abs().max().item<float>(), 1e-3);
  EXPECT_LT(MaxAbsDiff(GroupCorrelationFused(ref, src, rel, depth), expected), 1e-6);
  // Depth chunking gives the same volume.
  EXPECT_LT(MaxAbsDiff(GroupCorrelationReference(ref, src, rel, depth, 7), expected), 1e-7);
  // Some samples leave the image (zeros), some are inside.
  EXPECT_GT((expected == 0).sum().item<int64_t>(), 0);
  // Identity views: correlation = |ref|²/C = 1/C everywhere.
  const torch::Tensor same = GroupCorrelationFused(ref, ref, torch::eye(4).unsqueeze(0), depth);
  EXPECT_LT(MaxAbsDiff(same, torch::full_like(same, 1.f / c)), 1e-6);
}

TEST(Correlation, BatchOfTwoUsesPerSampleMatrices) {
  const int64_t h = 8, w = 12, c = 8, d = 8;
  const auto [r0, s0] = StereoPair(h, w, 0.2, 0.0);
  const auto [r1, s1] = StereoPair(h, w, -0.4, 0.1);
  const torch::Tensor rel = RelativeProjection(torch::cat({s0, s1}), torch::cat({r0, r1}));
  const torch::Tensor ref = torch::randn({2, c, h, w}), src = torch::randn({2, c, h, w});
  const torch::Tensor depth = torch::linspace(2, 9, d).view({1, d, 1, 1}).expand({2, d, h, w}).contiguous();
  torch::NoGradGuard no_grad;
  const torch::Tensor both = GroupCorrelationFused(ref, src, rel, depth);
  const torch::Tensor one = GroupCorrelationReference(ref.narrow(0, 1, 1), src.narrow(0, 1, 1), rel.narrow(0, 1, 1),
                                                      depth.narrow(0, 1, 1));
  EXPECT_LT(MaxAbsDiff(both.narrow(0, 1, 1), one), 1e-6);
  EXPECT_THROW(RelativeProjection(s0, torch::zeros({1, 4, 4})), igev::Error);
}

TEST(PixelViewWeight, SoftmaxMaxIsWithinBounds) {
  PixelViewWeight pvw(1);
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({2, 1, 64, 6, 7}) * 0.02;
  const torch::Tensor wgt = pvw->forward(x);
  ASSERT_EQ(wgt.sizes(), torch::IntArrayRef({2, 1, 6, 7}));
  EXPECT_GE(wgt.min().item<float>(), 1.f / 64 - 1e-6);
  EXPECT_LE(wgt.max().item<float>(), 1.f);
}

TEST(CorrBlock, LookupOrderAndLevels) {
  // Volumes whose value is the depth index (Cg) and 100 + index (C0): the lookup at disp returns
  // disp + k at level 0 and disp/2 + k − 0.5 (averages of pairs) at level 1, zeros outside.
  const int64_t d = 64, h = 2, w = 3;
  const torch::Tensor idx = torch::arange(0, d, torch::kFloat32).view({1, 1, d, 1, 1}).expand({1, 1, d, h, w});
  const CorrBlock1DCostVolume block(idx + 100, idx.contiguous(), 4);
  const torch::Tensor disp = torch::full({1, 1, h, w}, 10.f);
  disp[0][0][1][2] = 1.5f;
  const torch::Tensor out = block(disp);
  ASSERT_EQ(out.sizes(), torch::IntArrayRef({1, 36, h, w}));
  for (int k = 0; k < 9; ++k) {
    EXPECT_NEAR(out[0][k][0][0].item<float>(), 10 + k - 4, 1e-5);                 // Cg level 0
    EXPECT_NEAR(out[0][9 + k][0][0].item<float>(), 100 + 10 + k - 4, 1e-4);       // C0 level 0
    EXPECT_NEAR(out[0][18 + k][0][0].item<float>(), 2 * (5 + k - 4) + 0.5, 1e-4);  // Cg level 1
  }
  // disp 1.5, k = −4 → position −2.5: outside, 0; k = −2 → −0.5: half of v[0] = 0.
  EXPECT_NEAR(out[0][0][1][2].item<float>(), 0.f, 1e-6);
  EXPECT_NEAR(out[0][9 + 2][1][2].item<float>(), 50.f, 1e-4);  // C0: 0.5 · 100
}

TEST(CorrBlock, DirectLoopEqualsDifferentiablePath) {
  const torch::Tensor c0 = torch::randn({2, 1, 64, 5, 7});
  const torch::Tensor cg = torch::randn({2, 1, 64, 5, 7}).requires_grad_(true);
  const CorrBlock1DCostVolume block(c0, cg, 4);
  const torch::Tensor disp = torch::rand({2, 1, 5, 7}) * 80 - 8;  // some taps fall outside
  const torch::Tensor out = block(disp);  // autograd on and a volume needs grad: the gather path
  torch::Tensor fast;
  {
    torch::NoGradGuard no_grad;  // the direct loop
    fast = block(disp);
  }
  EXPECT_LT(MaxAbsDiff(fast, out.detach()), 1e-6);
  out.sum().backward();
  EXPECT_GT(cg.grad().abs().sum().item<float>(), 0.f);
}

TEST(IGEVMVS, DepthConversionsRoundTrip) {
  const torch::Tensor dmin = torch::tensor({425.f, 1.2f}), dmax = torch::tensor({935.f, 3.5f});
  const torch::Tensor index = torch::rand({2, 1, 4, 5});
  const torch::Tensor depth = IndexToDepth(index, dmin, dmax);
  EXPECT_NEAR(IndexToDepth(torch::zeros({2, 1, 1, 1}), dmin, dmax)[0].item<float>(), 935.f, 1e-3);
  EXPECT_NEAR(IndexToDepth(torch::ones({2, 1, 1, 1}), dmin, dmax)[1].item<float>(), 1.2f, 1e-6);
  EXPECT_LT(MaxAbsDiff(DepthToIndex(depth, dmin, dmax), index), 1e-4);
}

TEST(IGEVMVS, QuarterResolutionProjectionScalesIntrinsics) {
  torch::Tensor k = torch::eye(3).view({1, 1, 3, 3}).repeat({1, 2, 1, 1});
  k.select(1, 0)[0][0][0] = 400.f;
  k.select(1, 0)[0][0][2] = 320.f;
  k.select(1, 0)[0][1][2] = 256.f;
  torch::Tensor e = torch::eye(4).view({1, 1, 4, 4}).repeat({1, 2, 1, 1});
  e.select(1, 1)[0][0][3] = 2.f;
  const torch::Tensor p = QuarterResolutionProjection(k, e);
  EXPECT_FLOAT_EQ(p[0][0][0][0].item<float>(), 100.f);
  EXPECT_FLOAT_EQ(p[0][0][1][2].item<float>(), 64.f);
  EXPECT_FLOAT_EQ(p[0][0][3][3].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(p[0][1][0][3].item<float>(), 0.5f);  // K/4 · t
}

}  // namespace
}  // namespace igev::mvs
