// Unit tests of the IGEV-Stereo-only modules against hand-derived values and the Python semantics
// (no fixtures needed).
#include <torch/torch.h>

#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include "io/base/check.h"
#include "stereo/core/module_util.h"
#include "stereo/stereo_modules.h"
#include "tests/testing.h"
#include "tests/parity_testing.h"

namespace igev::stereo {
namespace {

using igev::testing::MaxAbsDiff;

TEST(InputPadder, SplitsLikeTheAuthorsSintelMode) {
  // Reference §7: KITTI 375×1242 → top 4, bottom 5, left 3, right 3.
  const InputPadder kitti(375, 1242);
  EXPECT_EQ(kitti.top(), 4);
  EXPECT_EQ(kitti.bottom(), 5);
  EXPECT_EQ(kitti.left(), 3);
  EXPECT_EQ(kitti.right(), 3);
  EXPECT_EQ(kitti.padded_height(), 384);
  EXPECT_EQ(kitti.padded_width(), 1248);
  // Multiples of 32 are left alone (the Python formula's "% 32").
  const InputPadder exact(96, 256);
  EXPECT_TRUE(exact.IsIdentity());
  // Middlebury-Q Adirondack 496×718 → 512×736: 16 rows (8 top, 8 bottom), 18 columns (9, 9).
  const InputPadder adirondack(496, 718);
  EXPECT_EQ(adirondack.top(), 8);
  EXPECT_EQ(adirondack.bottom(), 8);
  EXPECT_EQ(adirondack.left(), 9);
  EXPECT_EQ(adirondack.right(), 9);
  const InputPadder odd(33, 1);
  EXPECT_EQ(odd.top(), 15);
  EXPECT_EQ(odd.bottom(), 16);
  EXPECT_EQ(odd.left(), 15);
  EXPECT_EQ(odd.right(), 16);
}

TEST(InputPadder, ReplicatesBordersAndUnpadsBack) {
  const InputPadder padder(5, 7, 4);  // pad 3 rows (1 top, 2 bottom), 1 column (0 left, 1 right)
  const torch::Tensor x = torch::arange(35, torch::kFloat32).view({1, 1, 5, 7});
  const torch::Tensor p = padder.Pad(x);
  ASSERT_EQ(p.sizes(), (std::vector<int64_t>{1, 1, 8, 8}));
  EXPECT_EQ(p[0][0][0][0].item<float>(), 0.f);             // top row replicates row 0
  EXPECT_EQ(p[0][0][7][7].item<float>(), 34.f);            // bottom-right corner replicates (4, 6)
  EXPECT_EQ(p[0][0][3][7].item<float>(), 2 * 7 + 6.f);     // right column replicates column 6
  EXPECT_TRUE(padder.Unpad(p).equal(x));
  EXPECT_THROW(padder.Pad(torch::zeros({1, 1, 6, 7})), igev::Error);
  EXPECT_THROW(padder.Unpad(torch::zeros({1, 1, 5, 7})), igev::Error);
}

TEST(GwcVolume, MatchesTheDefinitionAndTheFusedKernel) {
  const torch::Tensor left = torch::randn({2, 16, 3, 11});
  const torch::Tensor right = torch::randn({2, 16, 3, 11});
  const torch::Tensor ref = BuildGwcVolumeReference(left, right, 6, 4);
  ASSERT_EQ(ref.sizes(), (std::vector<int64_t>{2, 4, 6, 3, 11}));
  // V[b,g,d,y,x] = mean_c∈g L[c,y,x]·R[c,y,x−d] for x ≥ d, else 0.
  const int64_t b = 1, g = 2, d = 3, y = 1, x = 7;
  const double expected =
      (left[b].narrow(0, g * 4, 4).select(1, y).select(1, x) * right[b].narrow(0, g * 4, 4).select(1, y).select(1, x - d))
          .mean()
          .item<double>();
  EXPECT_NEAR(ref[b][g][d][y][x].item<double>(), expected, 1e-6);
  EXPECT_EQ(ref.select(2, 5).narrow(3, 0, 5).abs().max().item<float>(), 0.f) << "x < d must be 0";
  EXPECT_NE(ref.select(2, 5).narrow(3, 5, 6).abs().max().item<float>(), 0.f);
  torch::NoGradGuard no_grad;
  const torch::Tensor fused = BuildGwcVolumeFused(left.contiguous(torch::MemoryFormat::ChannelsLast), right, 6, 4);
  EXPECT_LT(MaxAbsDiff(fused, ref), 1e-6);
  // More disparities than columns: the extra slices are zero.
  EXPECT_EQ(BuildGwcVolumeFused(left, right, 16, 4).narrow(2, 11, 5).abs().max().item<float>(), 0.f);
  EXPECT_LT(MaxAbsDiff(BuildGwcVolumeFused(left, right, 16, 4), BuildGwcVolumeReference(left, right, 16, 4)), 1e-6);
  EXPECT_THROW(BuildGwcVolumeReference(left, right, 6, 5), igev::Error);
}

TEST(DisparityRegression, IsTheExpectation) {
  torch::Tensor prob = torch::zeros({1, 4, 1, 2});
  prob[0][2][0][0] = 1.f;
  prob[0][1][0][1] = 0.5f;
  prob[0][3][0][1] = 0.5f;
  const torch::Tensor d = DisparityRegression(prob);
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{1, 1, 1, 2}));
  EXPECT_FLOAT_EQ(d[0][0][0][0].item<float>(), 2.f);
  EXPECT_FLOAT_EQ(d[0][0][0][1].item<float>(), 2.f);
}

TEST(CombinedGeoEncodingVolume, LookupLayoutAndValues) {
  const int64_t b = 1, c = 5, h = 2, w = 12, cg = 3, dd = 8;
  const torch::Tensor l = torch::randn({b, c, h, w});
  const torch::Tensor r = torch::randn({b, c, h, w});
  const torch::Tensor geo = torch::randn({b, cg, dd, h, w});
  const CombinedGeoEncodingVolume fn(l, r, geo, 2, 1);
  EXPECT_EQ(fn.channels(), 2 * 3 * (cg + 1));
  // All-pairs correlation is a channel sum.
  const int64_t y = 1, x1 = 4, x2 = 9;
  EXPECT_NEAR(fn.init_corr()[y * w + x1][x2].item<double>(), (l[0].select(1, y).select(1, x1) * r[0].select(1, y).select(1, x2)).sum().item<double>(), 1e-5);

  // Integer disparity 3 at pixel (y=1, x=4): level 0 reads G at 2, 3, 4 and corr at x − d + k = 0, 1, 2;
  // level 1 reads the pair averages at 0.5, 1.5, 2.5 (G, length 4) and 0, 0.5, 1.5... (corr, length 6).
  torch::Tensor disp = torch::full({b, 1, h, w}, 3.f);
  const torch::Tensor out = fn(disp, /*fused=*/false);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{b, fn.channels(), h, w}));
  const torch::Tensor px = out[0].select(1, y).select(1, x1);  // (channels,)
  for (int64_t ch = 0; ch < cg; ++ch) {
    for (int64_t k = 0; k < 3; ++k) {
      EXPECT_NEAR(px[ch * 3 + k].item<double>(), geo[0][ch][2 + k][y][x1].item<double>(), 1e-6) << ch << " " << k;
    }
  }
  for (int64_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(px[cg * 3 + k].item<double>(), fn.init_corr()[y * w + x1][x1 - 3 - 1 + k].item<double>(), 1e-5);
  }
  // Level 1, G channel 0, k = 0 sits at 1.5 − 1 = 0.5 in the pooled volume: mean of pooled[0], pooled[1].
  const torch::Tensor g = geo[0][0].select(1, y).select(1, x1);  // (D,)
  const double pooled0 = (g[0].item<double>() + g[1].item<double>()) / 2;
  const double pooled1 = (g[2].item<double>() + g[3].item<double>()) / 2;
  EXPECT_NEAR(px[(cg + 1) * 3].item<double>(), (pooled0 + pooled1) / 2, 1e-6);
  // Outside the volume reads 0: disparity −10 at level 0 only reaches indices −11..−9.
  disp.fill_(-10.f);
  const torch::Tensor outside = fn(disp, false)[0].select(1, y).select(1, x1);
  EXPECT_EQ(outside.narrow(0, 0, cg * 3).abs().max().item<float>(), 0.f);

  // The fused kernel agrees with the reference on random fractional disparities (some outside).
  const torch::Tensor random_disp = torch::rand({b, 1, h, w}) * 14 - 3;
  torch::NoGradGuard no_grad;
  EXPECT_LT(MaxAbsDiff(fn(random_disp, true), fn(random_disp, false)), 1e-5);
}

TEST(CombinedGeoEncodingVolume, ReferenceLookupIsDifferentiableInTheVolumes) {
  const torch::Tensor l = torch::randn({1, 4, 2, 8}, torch::requires_grad());
  const torch::Tensor r = torch::randn({1, 4, 2, 8});
  const torch::Tensor geo = torch::randn({1, 2, 8, 2, 8}, torch::requires_grad());
  const CombinedGeoEncodingVolume fn(l, r, geo, 2, 4);
  const torch::Tensor disp = torch::rand({1, 1, 2, 8}) * 4;
  fn(disp, false).sum().backward();
  ASSERT_TRUE(geo.grad().defined());
  ASSERT_TRUE(l.grad().defined());
  EXPECT_GT(geo.grad().abs().sum().item<float>(), 0.f);
  EXPECT_GT(l.grad().abs().sum().item<float>(), 0.f);
}

TEST(ResidualBlock, DownsampleSharesNorm3) {
  ResidualBlock block(64, 96, 2);
  ASSERT_TRUE(block->downsample);
  EXPECT_EQ(block->downsample[1].get(), block->norm3.ptr().get());
  const auto state = core::StateDictTensors(*block);
  std::vector<std::string> names;
  for (const auto& [name, t] : state) names.push_back(name);
  EXPECT_EQ(names.front(), "conv1.weight");
  EXPECT_NE(std::find(names.begin(), names.end(), "norm3.weight"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "downsample.1.weight"), names.end());
  block->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor y = block->forward(torch::randn({1, 64, 8, 10}));
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{1, 96, 4, 5}));
  EXPECT_GE(y.min().item<float>(), 0.f);
  ResidualBlock identity(32, 32, 1);
  EXPECT_FALSE(identity->downsample);
  EXPECT_FALSE(identity->norm3);
}

TEST(MultiBasicEncoder, OutputsThreeLevels) {
  const std::array<int64_t, 3> dims = {128, 128, 128};
  MultiBasicEncoder cnet(dims, dims);
  cnet->eval();
  torch::NoGradGuard no_grad;
  const ContextLevels out = cnet->forward(torch::randn({1, 3, 64, 96}), 3);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0][0].sizes(), (std::vector<int64_t>{1, 128, 16, 24}));
  EXPECT_EQ(out[1][1].sizes(), (std::vector<int64_t>{1, 128, 8, 12}));
  EXPECT_EQ(out[2][0].sizes(), (std::vector<int64_t>{1, 128, 4, 6}));
  EXPECT_EQ(cnet->forward(torch::randn({1, 3, 64, 96}), 2).size(), 2u);
}

TEST(ResidualBlock, FoldedInferenceEqualsTheModules) {
  ResidualBlock block(16, 24, 2);
  {
    torch::NoGradGuard no_grad;
    for (auto& b : block->named_buffers()) {
      if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
      if (b.key().find("running_mean") != std::string::npos) b.value().normal_();
    }
  }
  block->eval();
  const torch::Tensor x = torch::randn({1, 16, 10, 12});
  const torch::Tensor reference = block->forward(x);  // autograd on: the unfolded modules
  torch::NoGradGuard no_grad;
  EXPECT_LT(MaxAbsDiff(block->forward(x), reference), 1e-5);
}

}  // namespace
}  // namespace igev::stereo
