// Unit tests of the shared IGEV layers against hand-derived values and the Python semantics, and
// (OnTestDevice) the layers on $IGEV_TEST_DEVICE against the same layers on the CPU.
#include <torch/torch.h>

#include "io/base/check.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/extractor.h"
#include "stereo/core/fast_ops.h"
#include "stereo/core/module_util.h"
#include "stereo/core/runtime.h"
#include "stereo/core/sampling.h"
#include "stereo/core/submodule.h"
#include "stereo/core/update.h"
#include "stereo/core/winograd_conv.h"
#include "tests/test_device.h"
#include "tests/testing.h"
#include "tests/parity_testing.h"

namespace igev::core {
namespace {

using igev::testing::MaxAbsDiff;

TEST(FastOps, CatChannelsEqualsCat) {
  const auto cl = torch::MemoryFormat::ChannelsLast;
  const torch::Tensor a = torch::randn({2, 5, 3, 4}).contiguous(cl);
  const torch::Tensor b = torch::randn({2, 1, 3, 4});
  const torch::Tensor c = torch::randn({2, 7, 3, 4}).contiguous(cl);
  const torch::Tensor out = CatChannels({a, b, c});
  EXPECT_TRUE(out.is_contiguous(cl));
  EXPECT_TRUE(out.equal(torch::cat({a, b, c}, 1)));
  EXPECT_TRUE(CatChannels({b, a}).equal(torch::cat({b, a}, 1)));
  EXPECT_THROW(CatChannels({a, torch::zeros({2, 1, 3, 5})}), igev::Error);
}

TEST(FastOps, FoldedConvBatchNormEqualsConvThenNorm) {
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(6, 8, 3).stride(2).padding(1));
  torch::nn::BatchNorm2d bn(8);
  {
    torch::NoGradGuard no_grad;
    bn->running_mean.normal_();
    bn->running_var.uniform_(0.5, 2.0);
    bn->weight.normal_();
    bn->bias.normal_();
  }
  bn->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({2, 6, 9, 11}).contiguous(torch::MemoryFormat::ChannelsLast);
  FoldedConvBatchNorm folded;
  EXPECT_LT(MaxAbsDiff(folded.Forward(x, conv, bn), bn->forward(conv->forward(x))), 1e-5);
  // A changed statistic (e.g. a checkpoint loaded later) is picked up.
  bn->running_mean.add_(3.0);
  EXPECT_LT(MaxAbsDiff(folded.Forward(x, conv, bn), bn->forward(conv->forward(x))), 1e-5);
}

TEST(WinogradConv3x3, EqualsDirectConvolutionAndTracksWeights) {
  if (!WinogradAvailable()) GTEST_SKIP() << "built without oneDNN (libdnnl-dev) or the CPU lacks AVX-512";
  torch::NoGradGuard no_grad;
  const auto cl = torch::MemoryFormat::ChannelsLast;
  // 40 output channels: padded to 48 inside, narrowed back. Input in both memory formats.
  torch::Tensor w = torch::randn({40, 32, 3, 3}) * 0.1;
  const torch::Tensor b = torch::randn({40});
  const torch::Tensor x = torch::randn({2, 32, 13, 21});
  WinogradConv3x3 conv;
  for (const torch::Tensor& input : {x, x.contiguous(cl)}) {
    const torch::Tensor direct = torch::conv2d(input, w, b, 1, 1);
    const torch::Tensor fast = conv.Forward(input, w, b);
    EXPECT_TRUE(conv.last_used_winograd());
    ASSERT_EQ(fast.sizes(), direct.sizes());
    EXPECT_LT(MaxAbsDiff(fast, direct), 2e-5 * direct.abs().max().item<float>());
  }
  // Weights changed in place (a checkpoint loaded later): the cached Winograd weights follow.
  w.mul_(-2);
  EXPECT_LT(MaxAbsDiff(conv.Forward(x, w, b), torch::conv2d(x, w, b, 1, 1)), 1e-4);
  // A map large enough to run in row bands (45 rows x 200 columns: bands of 20, 20 and 5 rows,
  // three kinds of primitive): the seams between bands must not show.
  const torch::Tensor wide = torch::randn({1, 32, 45, 200});
  const torch::Tensor wide_direct = torch::conv2d(wide, w, b, 1, 1);
  EXPECT_LT(MaxAbsDiff(conv.Forward(wide, w, b), wide_direct), 2e-5 * wide_direct.abs().max().item<float>());
  // No bias; a smaller map (the cache is rebuilt for the new shape).
  const torch::Tensor x2 = torch::randn({1, 32, 5, 6});
  EXPECT_LT(MaxAbsDiff(conv.Forward(x2, w, {}), torch::conv2d(x2, w, {}, 1, 1)), 1e-4);
}

TEST(WinogradConv3x3, FallsBackToTorchWhereTheKernelDoesNotApply) {
  const torch::Tensor w = torch::randn({16, 8, 3, 3});
  const torch::Tensor x = torch::randn({1, 8, 6, 7});
  WinogradConv3x3 conv;
  {
    torch::NoGradGuard no_grad;
    // 8 input channels (not a multiple of 16), and the explicit off switch.
    EXPECT_TRUE(conv.Forward(x, w, {}).equal(torch::conv2d(x, w, {}, 1, 1)));
    EXPECT_FALSE(conv.last_used_winograd());
    const torch::Tensor w16 = torch::randn({16, 16, 3, 3});
    const torch::Tensor x16 = torch::randn({1, 16, 6, 7});
    EXPECT_TRUE(conv.Forward(x16, w16, {}, /*enabled=*/false).equal(torch::conv2d(x16, w16, {}, 1, 1)));
    EXPECT_FALSE(conv.last_used_winograd());
  }
  // Autograd: gradients must flow, so LibTorch's convolution runs.
  const torch::Tensor w16 = torch::randn({16, 16, 3, 3}, torch::requires_grad());
  const torch::Tensor y = conv.Forward(torch::randn({1, 16, 6, 7}), w16, {});
  EXPECT_FALSE(conv.last_used_winograd());
  EXPECT_TRUE(y.requires_grad());
}

TEST(Sampling, BilinearSampler1DInterpolatesWithZerosOutside) {
  // v = [1, 2, ..., 8]; x = −0.5 gives 0.5·v[0], x = 7.5 gives 0.5·v[7] (reference §1), x = 2.25
  // gives 3.25, x = −1 and x = 8 give 0.
  const torch::Tensor img = torch::arange(1, 9, torch::kFloat32).view({1, 1, 1, 8});
  const torch::Tensor xs = torch::tensor({-0.5f, 7.5f, 2.25f, -1.f, 8.f, 0.f, 7.f});
  const torch::Tensor coords = torch::stack({xs, torch::zeros_like(xs)}, -1).view({1, 1, 7, 2});
  const torch::Tensor out = BilinearSampler1D(img, coords).flatten();
  const torch::Tensor expected = torch::tensor({0.5f, 4.f, 3.25f, 0.f, 0.f, 1.f, 8.f});
  EXPECT_LT(MaxAbsDiff(out, expected), 1e-6);
  // The direct lookup agrees.
  EXPECT_LT(MaxAbsDiff(LinearLookup1D(img.view({1, 8}), xs.view({1, 7})).flatten(), expected), 1e-6);
}

TEST(Sampling, LinearLookupMatchesGridSampleOnRandomData) {
  const torch::Tensor vol = torch::randn({50, 64});
  const torch::Tensor pos = torch::rand({50, 9}) * 80 - 8;
  const torch::Tensor coords = torch::stack({pos, torch::zeros_like(pos)}, -1).view({50, 1, 9, 2});
  const torch::Tensor a = BilinearSampler1D(vol.view({50, 1, 1, 64}), coords).view({50, 9});
  // grid_sample takes the position through normalised coordinates and back, which costs up to
  // ~|x|·2^-24 ≈ 5e-6 px at x = 72, times a slope of up to ~8 between N(0,1) neighbours. The old
  // bound of 1e-5 failed about one run in 30 (1.001e-5: its vector paths vary with alignment).
  EXPECT_LT(MaxAbsDiff(a, LinearLookup1D(vol, pos)), 5e-5);
}

TEST(Sampling, ContextUpsampleUsesTheNeighbourLayoutOfUnfold) {
  // Low-res 3×3 map; weight channel 1 selects the pixel above (offset (−1, 0)), zero-padded.
  const torch::Tensor low = torch::arange(1, 10, torch::kFloat32).view({1, 1, 3, 3});
  torch::Tensor weights = torch::zeros({1, 9, 12, 12});
  weights.select(1, 1).fill_(1.f);
  const torch::Tensor up = ContextUpsample(low, weights);
  ASSERT_EQ(up.sizes(), torch::IntArrayRef({1, 12, 12}));
  EXPECT_FLOAT_EQ(up[0][0][0].item<float>(), 0.f);   // above row 0: padding
  EXPECT_FLOAT_EQ(up[0][4][0].item<float>(), 1.f);   // full-res (4,0) reads low (1,0), above it (0,0) = 1
  EXPECT_FLOAT_EQ(up[0][11][11].item<float>(), 6.f); // low (2,2): above is (1,2) = 6
  // Centre channel 4 with weight 1 is a nearest ×4 upsampling.
  weights.zero_();
  weights.select(1, 4).fill_(1.f);
  EXPECT_FLOAT_EQ(ContextUpsample(low, weights)[0][7][9].item<float>(), 6.f);  // low (1,2)
}

TEST(Sampling, Pool2xCountsPadding) {
  const torch::Tensor x = torch::ones({1, 1, 4, 4});
  const torch::Tensor y = Pool2x(x);
  ASSERT_EQ(y.sizes(), torch::IntArrayRef({1, 1, 2, 2}));
  EXPECT_NEAR(y[0][0][0][0].item<float>(), 4.f / 9.f, 1e-6);  // corner: 4 of 9 taps inside
  EXPECT_NEAR(y[0][0][1][1].item<float>(), 1.f, 1e-6);
}

TEST(Sampling, InterpAlignsCorners) {
  const torch::Tensor x = torch::tensor({0.f, 1.f}).view({1, 1, 1, 2});
  const torch::Tensor dest = torch::zeros({1, 1, 1, 5});
  const torch::Tensor y = Interp(x, dest).flatten();
  EXPECT_LT(MaxAbsDiff(y, torch::tensor({0.f, 0.25f, 0.5f, 0.75f, 1.f})), 1e-6);
}

TEST(Submodule, InstanceNormMatchesLibTorch) {
  const torch::Tensor x = torch::randn({2, 5, 7, 9}) * 3 + 1;
  const torch::Tensor expected = torch::instance_norm(x, {}, {}, {}, {}, true, 0.1, 1e-5, false);
  EXPECT_LT(MaxAbsDiff(InstanceNorm_(x.clone()), expected), 1e-5);
  torch::NoGradGuard no_grad;  // the in-place kernels, channels-last and NCHW
  EXPECT_LT(MaxAbsDiff(InstanceNorm_(x.contiguous(torch::MemoryFormat::ChannelsLast)), expected), 1e-5);
  EXPECT_LT(MaxAbsDiff(InstanceNorm_(x.clone()), expected), 1e-5);
  const torch::Tensor v = torch::randn({1, 3, 4, 6, 5}) + 10;  // 3-D, large mean
  const torch::Tensor v_expected = torch::instance_norm(v, {}, {}, {}, {}, true, 0.1, 1e-5, false);
  EXPECT_LT(MaxAbsDiff(InstanceNorm_(v.contiguous(torch::MemoryFormat::ChannelsLast3d)), v_expected), 1e-4);
  EXPECT_LT(MaxAbsDiff(InstanceNorm_(v.clone()), v_expected), 1e-4);
}

TEST(Submodule, BasicConvAlwaysRegistersItsNorm) {
  BasicConvOptions o = ConvOpts(16, 1, 4, 2, 1, /*is_3d=*/true, /*deconv=*/true);
  o.norm = false;
  o.relu = false;
  BasicConv conv(o);
  const auto state = StateDictTensors(*conv);
  ASSERT_EQ(state.size(), 6u);
  EXPECT_EQ(state[0].first, "conv.weight");
  EXPECT_EQ(state[0].second.sizes(), torch::IntArrayRef({16, 1, 4, 4, 4}));  // ConvTranspose: [in, out, k...]
  EXPECT_EQ(state[1].first, "bn.weight");
  EXPECT_EQ(state[5].first, "bn.num_batches_tracked");
  // Without norm and relu the output is the plain transposed convolution (negative values kept).
  torch::NoGradGuard no_grad;
  conv->eval();
  const torch::Tensor x = torch::randn({1, 16, 2, 2, 2});
  const torch::Tensor y = conv->forward(x);
  EXPECT_EQ(y.sizes(), torch::IntArrayRef({1, 1, 4, 4, 4}));
  EXPECT_LT(y.min().item<float>(), 0.f);
  BasicConvIN in_conv(ConvOpts(3, 4, 3, 1, 1));
  EXPECT_EQ(StateDictTensors(*in_conv).size(), 1u);  // IN has no parameters
}

TEST(Submodule, Conv2xResizesToRemAndConcatsXFirst) {
  Conv2xIN up(Conv2xOptions(8, 4));
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({1, 8, 3, 5});
  const torch::Tensor rem = torch::randn({1, 4, 7, 9});  // not exactly 2× → nearest resize
  EXPECT_EQ(up->forward(x, rem).sizes(), torch::IntArrayRef({1, 8, 7, 9}));
  const torch::Tensor a = torch::full({1, 2, 2, 2}, 1.f), b = torch::full({1, 2, 2, 2}, 2.f);
  const torch::Tensor cat = ResizeAndConcat(a, b);
  EXPECT_FLOAT_EQ(cat[0][0][0][0].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(cat[0][3][0][0].item<float>(), 2.f);
}

TEST(Submodule, HourglassShapesForBothNetworks) {
  torch::NoGradGuard no_grad;
  const std::vector<torch::Tensor> feats = {torch::randn({1, 96, 16, 16}), torch::randn({1, 64, 8, 8}),
                                            torch::randn({1, 192, 4, 4}), torch::randn({1, 160, 2, 2})};
  Hourglass mvs(8, 1), stereo(8, 8);
  mvs->eval();
  stereo->eval();
  const torch::Tensor x = torch::randn({1, 8, 16, 16, 16});
  EXPECT_EQ(mvs->forward(x, feats).sizes(), torch::IntArrayRef({1, 1, 16, 16, 16}));
  EXPECT_EQ(stereo->forward(x, feats).sizes(), torch::IntArrayRef({1, 8, 16, 16, 16}));
  EXPECT_EQ(StateDictTensors(*mvs).size(), StateDictTensors(*stereo).size());
  EXPECT_THROW(mvs->forward(torch::randn({1, 8, 12, 16, 16}), feats), igev::Error);  // D not a multiple of 8
}

TEST(Update, FusedGruEqualsThePythonFormula) {
  ConvGRU gru(16, 24);
  const torch::Tensor h = torch::tanh(torch::randn({2, 16, 9, 11}));
  const std::vector<torch::Tensor> x = {torch::randn({2, 10, 9, 11}), torch::randn({2, 14, 9, 11})};
  GruContext ctx{torch::randn({2, 16, 9, 11}), torch::randn({2, 16, 9, 11}), torch::randn({2, 16, 9, 11})};
  torch::NoGradGuard no_grad;
  for (const GruContext& c : {GruContext(), ctx}) {
    const torch::Tensor ref = gru->forward(h, c, x);
    EXPECT_LT(MaxAbsDiff(gru->ForwardFused(h, c, x), ref), 1e-5);
    // By hand: z, r, q from the concatenated inputs.
    const torch::Tensor xx = torch::cat(x, 1), hx = torch::cat({h, xx}, 1);
    torch::Tensor z = gru->convz->forward(hx), r = gru->convr->forward(hx);
    if (c.defined()) {
      z = z + c.cz;
      r = r + c.cr;
    }
    z = z.sigmoid();
    r = r.sigmoid();
    torch::Tensor q = gru->convq->forward(torch::cat({r * h, xx}, 1));
    if (c.defined()) q = q + c.cq;
    EXPECT_LT(MaxAbsDiff(ref, (1 - z) * h + z * q.tanh()), 1e-6);
  }
  // The fused weights follow parameter updates.
  gru->convz->bias.add_(1.0);
  EXPECT_LT(MaxAbsDiff(gru->ForwardFused(h, {}, x), gru->forward(h, {}, x)), 1e-5);
}

TEST(Update, UpdateBlockShapesAndNames) {
  UpdateBlockOptions mvs_options;
  BasicMultiUpdateBlock block(mvs_options);
  const auto state = StateDictTensors(*block);
  EXPECT_EQ(state.front().first, "encoder.convc1.weight");
  EXPECT_EQ(state.front().second.sizes(), torch::IntArrayRef({64, 36, 1, 1}));
  EXPECT_EQ(state.back().first, "mask_feat_4.0.bias");
  UpdateBlockOptions stereo_options;
  stereo_options.cor_planes = 162;
  BasicMultiUpdateBlock stereo(stereo_options);
  EXPECT_EQ(StateDictTensors(*stereo).front().second.sizes(), torch::IntArrayRef({64, 162, 1, 1}));

  const std::vector<torch::Tensor> net = {torch::randn({1, 128, 16, 20}).tanh(), torch::randn({1, 128, 8, 10}).tanh(),
                                          torch::randn({1, 128, 4, 5}).tanh()};
  const torch::Tensor corr = torch::randn({1, 36, 16, 20});
  const torch::Tensor disp = torch::rand({1, 1, 16, 20}) * 63;
  const UpdateBlockOutput slow = block->forward(net, {}, corr, disp);
  EXPECT_EQ(slow.delta_disp.sizes(), torch::IntArrayRef({1, 1, 16, 20}));
  EXPECT_EQ(slow.mask_feat_4.sizes(), torch::IntArrayRef({1, 32, 16, 20}));
  // Autograd on: the unfused path; off: the fused one. Same numbers.
  torch::NoGradGuard no_grad;
  const UpdateBlockOutput fast = block->forward(net, {}, corr, disp);
  for (int k = 0; k < 3; ++k) EXPECT_LT(MaxAbsDiff(fast.net[k], slow.net[k]), 1e-5);
  EXPECT_LT(MaxAbsDiff(fast.delta_disp, slow.delta_disp), 1e-4);
  // Motion features end with the raw disparity.
  const torch::Tensor motion = block->encoder->forward(disp, corr);
  EXPECT_EQ(motion.size(1), 128);
  EXPECT_LT(MaxAbsDiff(motion.select(1, 127), disp.select(1, 0)), 0.f + 1e-7);
}

TEST(Extractor, FeaturePyramidShapesAndStemActivation) {
  torch::NoGradGuard no_grad;
  Feature relu6, none(FeatureOptions{StemActivation::kNone});
  relu6->eval();
  none->eval();
  // Same weights in both.
  const auto a = StateDictTensors(*relu6), b = StateDictTensors(*none);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) b[i].second.copy_(a[i].second);
  const torch::Tensor x = torch::rand({2, 3, 64, 96}) * 2 - 1;
  const std::vector<torch::Tensor> fa = relu6->forward(x), fb = none->forward(x);
  ASSERT_EQ(fa.size(), 4u);
  EXPECT_EQ(fa[0].sizes(), torch::IntArrayRef({2, 48, 16, 24}));
  EXPECT_EQ(fa[1].sizes(), torch::IntArrayRef({2, 64, 8, 12}));
  EXPECT_EQ(fa[2].sizes(), torch::IntArrayRef({2, 192, 4, 6}));
  EXPECT_EQ(fa[3].sizes(), torch::IntArrayRef({2, 160, 2, 3}));
  // The stem activation matters (x4 is instance-normalised, so the difference is not tiny there,
  // unlike the raw backbone output whose magnitude decays through the default-initialised blocks).
  EXPECT_GT(MaxAbsDiff(fa[0], fb[0]), 1e-3);
  EXPECT_THROW(relu6->forward(torch::rand({1, 3, 48, 64})), igev::Error);
  EXPECT_EQ(ParseStemActivation("none"), StemActivation::kNone);
  EXPECT_THROW(ParseStemActivation("relu"), igev::Error);
  // timm key layout.
  EXPECT_EQ(a[6].first, "block0.0.0.conv_dw.weight");
  bool found = false;
  for (const auto& [name, t] : a) found |= name == "block3.1.2.conv_pwl.weight" && t.size(0) == 96 && t.size(1) == 576;
  EXPECT_TRUE(found);
}

TEST(Runtime, ThreadsAndDevices) {
  EXPECT_GE(SetNumThreads(), 1);
  EXPECT_EQ(SetNumThreads(1), 1);
  SetNumThreads();
  EXPECT_EQ(CheckDeviceName("cpu"), "cpu");
  EXPECT_THROW(CheckDeviceName("tpu"), igev::Error);
  if (!CudaAvailable()) {
    EXPECT_THROW(CheckDeviceName("cuda"), igev::Error);
  }
}

}  // namespace
}  // namespace igev::core

// ---- The layers on the test device (IGEV_TEST_DEVICE, tests/test_device.h) against the CPU. On
// CPU both sides are the CPU and the comparisons are trivial; on CUDA they check the paths that the
// CPU fast kernels (fused GRU weights, in-place instance norm, folded BatchNorm, direct lookups)
// hand over to LibTorch's generic ops there. Tolerance 1e-5 relative to max(1, max|x|): float32 in
// another summation order (TF32 off), one layer deep.
namespace igev::core {
namespace {

using testing::Host;

class OnTestDevice : public ::testing::Test {
 protected:
  void SetUp() override { IGEV_PREPARE_TEST_DEVICE(); }
  static torch::Device Device() { return testing::TestDevice(); }
  static void ExpectMatchesCpu(const std::string& name, const torch::Tensor& on_device, const torch::Tensor& on_cpu,
                               double tol = 1e-5) {
    ASSERT_TRUE(on_device.defined() && on_cpu.defined()) << name;
    ASSERT_EQ(on_device.device().type(), Device().type()) << name << " did not run on the test device";
    ASSERT_EQ(on_device.sizes(), on_cpu.sizes()) << name;
    const torch::Tensor d = Host(on_device).to(torch::kFloat64), c = on_cpu.to(torch::kFloat64);
    const double scale = std::max(1.0, c.abs().max().item<double>());
    EXPECT_LE((d - c).abs().max().item<double>(), tol * scale) << name << " on " << testing::TestDeviceName();
  }
};

TEST_F(OnTestDevice, SamplingAndFastOpsMatchCpu) {
  torch::NoGradGuard no_grad;
  const torch::Device dev = Device();
  const torch::Tensor vol = torch::randn({50, 64});
  const torch::Tensor pos = torch::rand({50, 9}) * 80 - 8;
  const torch::Tensor coords = torch::stack({pos, torch::zeros_like(pos)}, -1).view({50, 1, 9, 2});
  ExpectMatchesCpu("BilinearSampler1D", BilinearSampler1D(vol.view({50, 1, 1, 64}).to(dev), coords.to(dev)),
                   BilinearSampler1D(vol.view({50, 1, 1, 64}), coords));
  ExpectMatchesCpu("LinearLookup1D", LinearLookup1D(vol.to(dev), pos.to(dev)), LinearLookup1D(vol, pos));
  const torch::Tensor low = torch::randn({2, 1, 6, 7}), weights = torch::randn({2, 9, 24, 28}).softmax(1);
  ExpectMatchesCpu("ContextUpsample", ContextUpsample(low.to(dev), weights.to(dev)), ContextUpsample(low, weights));
  const torch::Tensor x = torch::randn({2, 5, 9, 11});
  ExpectMatchesCpu("Pool2x", Pool2x(x.to(dev)), Pool2x(x));
  ExpectMatchesCpu("Interp", Interp(x.to(dev), torch::zeros({2, 5, 17, 23}, dev)), Interp(x, torch::zeros({2, 5, 17, 23})));
  const auto cl = torch::MemoryFormat::ChannelsLast;
  const torch::Tensor a = torch::randn({2, 5, 3, 4}).contiguous(cl), b = torch::randn({2, 1, 3, 4});
  ExpectMatchesCpu("CatChannels", CatChannels({a.to(dev), b.to(dev)}), CatChannels({a, b}), 0.0);
  // InstanceNorm_ works in place: each side on its own copy.
  const torch::Tensor v = torch::randn({2, 5, 7, 9}) * 3 + 1;
  const torch::Tensor v_cpu = InstanceNorm_(v.clone());
  ExpectMatchesCpu("InstanceNorm_", InstanceNorm_(v.clone().to(dev)), v_cpu);
  const torch::Tensor v3 = torch::randn({1, 3, 4, 6, 5}) + 10;
  const torch::Tensor v3_cpu = InstanceNorm_(v3.clone());
  ExpectMatchesCpu("InstanceNorm_ 3-D", InstanceNorm_(v3.clone().to(dev)), v3_cpu, 1e-4);
}

TEST_F(OnTestDevice, FoldedConvBatchNormMatchesCpu) {
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(6, 8, 3).stride(2).padding(1));
  torch::nn::BatchNorm2d bn(8);
  {
    torch::NoGradGuard no_grad;
    bn->running_mean.normal_();
    bn->running_var.uniform_(0.5, 2.0);
  }
  bn->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({2, 6, 9, 11}).contiguous(torch::MemoryFormat::ChannelsLast);
  FoldedConvBatchNorm on_cpu, on_device;
  const torch::Tensor expected = on_cpu.Forward(x, conv, bn);
  conv->to(Device());
  bn->to(Device());
  ExpectMatchesCpu("FoldedConvBatchNorm", on_device.Forward(x.to(Device()), conv, bn), expected);
  ExpectMatchesCpu("bn(conv(x))", bn->forward(conv->forward(x.to(Device()))), expected);
}

TEST_F(OnTestDevice, GruUpdateBlockHourglassAndFeatureMatchCpu) {
  const torch::Device dev = Device();
  auto to_dev = [&](const std::vector<torch::Tensor>& xs) {
    std::vector<torch::Tensor> out;
    for (const torch::Tensor& x : xs) out.push_back(x.to(dev));
    return out;
  };
  ConvGRU gru(16, 24);
  const torch::Tensor h = torch::tanh(torch::randn({2, 16, 9, 11}));
  const std::vector<torch::Tensor> x = {torch::randn({2, 10, 9, 11}), torch::randn({2, 14, 9, 11})};
  const GruContext ctx{torch::randn({2, 16, 9, 11}), torch::randn({2, 16, 9, 11}), torch::randn({2, 16, 9, 11})};
  UpdateBlockOptions mvs_options;
  BasicMultiUpdateBlock block(mvs_options);
  const std::vector<torch::Tensor> net = {torch::randn({1, 128, 16, 20}).tanh(), torch::randn({1, 128, 8, 10}).tanh(),
                                          torch::randn({1, 128, 4, 5}).tanh()};
  const torch::Tensor corr = torch::randn({1, 36, 16, 20});
  const torch::Tensor disp = torch::rand({1, 1, 16, 20}) * 63;
  const std::vector<torch::Tensor> feats = {torch::randn({1, 96, 16, 16}), torch::randn({1, 64, 8, 8}),
                                            torch::randn({1, 192, 4, 4}), torch::randn({1, 160, 2, 2})};
  Hourglass hourglass(8, 8);
  hourglass->eval();
  const torch::Tensor volume = torch::randn({1, 8, 16, 16, 16});
  Feature feature;
  feature->eval();
  const torch::Tensor image = torch::rand({2, 3, 64, 96}) * 2 - 1;
  torch::NoGradGuard no_grad;
  // On the CPU first, then the same modules moved to the device.
  const torch::Tensor gru_cpu = gru->ForwardFused(h, ctx, x);
  const UpdateBlockOutput block_cpu = block->forward(net, {}, corr, disp);
  const torch::Tensor hourglass_cpu = hourglass->forward(volume, feats);
  const std::vector<torch::Tensor> feature_cpu = feature->forward(image);
  gru->to(dev);
  block->to(dev);
  hourglass->to(dev);
  feature->to(dev);
  const GruContext ctx_dev{ctx.cz.to(dev), ctx.cr.to(dev), ctx.cq.to(dev)};
  ExpectMatchesCpu("ConvGRU fused", gru->ForwardFused(h.to(dev), ctx_dev, to_dev(x)), gru_cpu);
  ExpectMatchesCpu("ConvGRU", gru->forward(h.to(dev), ctx_dev, to_dev(x)), gru_cpu);
  const UpdateBlockOutput block_dev = block->forward(to_dev(net), {}, corr.to(dev), disp.to(dev));
  for (int k = 0; k < 3; ++k) ExpectMatchesCpu("update block net " + std::to_string(k), block_dev.net[k], block_cpu.net[k]);
  ExpectMatchesCpu("update block delta", block_dev.delta_disp, block_cpu.delta_disp, 1e-4);
  ExpectMatchesCpu("update block mask features", block_dev.mask_feat_4, block_cpu.mask_feat_4, 1e-4);
  ExpectMatchesCpu("Hourglass", hourglass->forward(volume.to(dev), to_dev(feats)), hourglass_cpu, 1e-4);
  const std::vector<torch::Tensor> feature_dev = feature->forward(image.to(dev));
  ASSERT_EQ(feature_dev.size(), feature_cpu.size());
  for (size_t i = 0; i < feature_cpu.size(); ++i) {
    ExpectMatchesCpu("Feature " + std::to_string(i), feature_dev[i], feature_cpu[i], 1e-4);
  }
}

}  // namespace
}  // namespace igev::core

namespace igev::core {
namespace {

TEST(CpuAllocator, ReusesLargeBlocksAndKeepsData) {
  EnableCachingCpuAllocator();
  const CachingCpuAllocatorStats before = GetCachingCpuAllocatorStats();
  {
    torch::Tensor a = torch::full({4, 1024, 1024}, 3.f);  // 16 MiB
    EXPECT_FLOAT_EQ(a.sum().item<float>(), 3.f * 4 * 1024 * 1024);
  }
  const CachingCpuAllocatorStats mid = GetCachingCpuAllocatorStats();
  EXPECT_GE(mid.cached_bytes, 16 << 20);
  torch::Tensor b = torch::ones({4, 1024, 1024});  // same size: served from the cache
  const CachingCpuAllocatorStats after = GetCachingCpuAllocatorStats();
  EXPECT_EQ(after.hits, mid.hits + 1);
  EXPECT_FLOAT_EQ(b.sum().item<float>(), 4.f * 1024 * 1024);
  EXPECT_GT(mid.misses, before.misses);
  // Small tensors and views work as before.
  torch::Tensor small = torch::arange(10, torch::kFloat32);
  EXPECT_FLOAT_EQ(small.narrow(0, 2, 3).sum().item<float>(), 9.f);
  b = torch::Tensor();
  ReleaseCachedCpuMemory();
  EXPECT_EQ(GetCachingCpuAllocatorStats().cached_bytes, 0);
}

}  // namespace
}  // namespace igev::core
