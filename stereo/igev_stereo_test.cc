// Parity of the IGEV-Stereo port with the authors' PyTorch code, on CPU in float32, against
// ../shared/fixtures/igev_stereo (see its README): the state_dict structure of
// ../shared/docs/igev_stereo_state_dict.txt, strict checkpoint loading, every recorded intermediate
// of case_a within 1e-4·max(1, max|x|), final disparities within 1e-3 px, case_b, padding of sizes
// that are not multiples of 32, a wrong checkpoint rejected with named keys, and one training step.
//
// IGEV_TEST_DEVICE=cuda runs the networks on the GPU (tests/test_device.h: TF32 off, cuDNN
// deterministic) with the CUDA tolerances below, and the shipped model on the GPU against the same
// model on the CPU (ShippedModelOnTestDeviceMatchesCpu). CPU runs are unchanged.
#include <ATen/autocast_mode.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "stereo/core/module_util.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "stereo/core/winograd_conv.h"
#include "stereo/igev_stereo.h"
#include "tests/parity_testing.h"
#include "tests/test_device.h"
#include "tests/testing.h"

namespace igev::stereo {
namespace {

using TensorMap = std::map<std::string, torch::Tensor>;
namespace F = torch::nn::functional;
using testing::DeviceTol;
using testing::ExpectClose;
using testing::Host;
using testing::MaxAbsDiff;
using testing::TestOnCpu;

// CPU: the parity bounds above. CUDA: 5x. The port's CPU path already differs from the authors' CPU
// run in summation order (oneDNN against PyTorch's kernels, the Winograd update block) and stays
// well inside the CPU bounds (the tests print the worst diff/tolerance ratio). On CUDA, with TF32
// off (test_device.h), every convolution is float32 but cuDNN picks its algorithm by heuristics
// (implicit GEMM, FFT or Winograd, with per-layer rounding up to ~1e-5 relative instead of ~1e-6),
// and cuBLAS / the CUDA reductions (softmax, instance norm) add in other orders; through the
// feature and context networks, the 3-D hourglass and the GRU iterations that stays below 5e-4
// relative and 5e-3 px, while a wrong operation moves disparities by a tenth of a pixel or more.
const double kIntermediateTol = DeviceTol(1e-4, 5e-4);  // relative to max(1, max|x|)
const double kDisparityTol = DeviceTol(1e-3, 5e-3);     // pixels

// A fixture tensor on the test device (the network moves its inputs itself; the loss terms of the
// training step need it).
torch::Tensor Dev(const torch::Tensor& t) { return t.to(testing::TestDevice()); }

std::string ShapeString(const torch::Tensor& t) {
  std::ostringstream s;
  s << "[";
  for (int64_t i = 0; i < t.dim(); ++i) s << (i ? "," : "") << t.size(i);
  s << "]";
  return s.str();
}

IGEVStereo LoadNet(const std::string& weights, const IGEVStereoOptions& options) {
  IGEVStereo net(options);
  core::LoadStateDictStrict(*net, core::LoadCheckpoint(weights, "module."), weights);
  net->eval();
  if (!TestOnCpu()) net->to(testing::TestDevice());
  return net;
}

using IGEVStereoParity = testing::ParityTest;

// ---- Structure (no weights needed, only the manifest).

TEST(IGEVStereoStructure, NamesShapesAndOrderMatchManifest) {
  IGEV_SHARED_OR_SKIP(manifest_path, "docs/igev_stereo_state_dict.txt");
  std::ifstream in(manifest_path);
  ASSERT_TRUE(in.good());
  std::vector<std::pair<std::string, std::string>> expected;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const size_t space = line.find(' ');
    ASSERT_NE(space, std::string::npos) << line;
    expected.emplace_back(line.substr(0, space), line.substr(space + 1));
  }
  IGEVStereo net;
  const auto state = core::StateDictTensors(*net);
  ASSERT_EQ(state.size(), expected.size());
  for (size_t i = 0; i < state.size(); ++i) {
    EXPECT_EQ(state[i].first, expected[i].first) << "entry " << i;
    EXPECT_EQ(ShapeString(state[i].second), expected[i].second) << state[i].first;
  }
}

TEST(IGEVStereoStructure, CountsAndAliasesMatchThePythonModel) {
  IGEVStereo net;
  const auto state = core::StateDictTensors(*net);
  // 770 state_dict entries; 12,598,114 parameters (reference §4), aliased BatchNorms counted once.
  EXPECT_EQ(state.size(), 770u);
  EXPECT_EQ(CountUniqueParameters(*net), 12598114);
  EXPECT_EQ(state.front().first, "cnet.norm1.weight");
  EXPECT_EQ(state.back().first, "classifier.weight");
  // norm3 and downsample.1 are one module: the same storage under both names.
  std::map<std::string, torch::Tensor> by_name(state.begin(), state.end());
  for (const std::string layer : {"layer2", "layer3", "layer4", "layer5"}) {
    const std::string a = "cnet." + layer + ".0.norm3.running_var";
    const std::string b = "cnet." + layer + ".0.downsample.1.running_var";
    ASSERT_TRUE(by_name.count(a) && by_name.count(b)) << layer;
    EXPECT_EQ(by_name[a].data_ptr(), by_name[b].data_ptr()) << layer;
  }
  EXPECT_FALSE(by_name.count("cnet.layer1.0.norm3.weight")) << "identity shortcuts have no norm3";
}

TEST(IGEVStereoStructure, OptionsAreChecked) {
  IGEVStereoOptions options;
  options.max_disp = 200;
  EXPECT_THROW(IGEVStereo{options}, igev::Error);
  options = IGEVStereoOptions();
  options.iterations = 0;
  EXPECT_THROW(IGEVStereo{options}, igev::Error);
  options = IGEVStereoOptions();
  options.n_gru_layers = 4;
  EXPECT_THROW(IGEVStereo{options}, igev::Error);
  options = IGEVStereoOptions();
  options.mixed_precision = true;
  EXPECT_THROW(IGEVStereo{options}, igev::Error);
}

TEST(IGEVStereoStructure, RejectsMismatchedInputs) {
  IGEVStereoOptions options;
  options.iterations = 1;
  IGEVStereo net(options);
  net->eval();
  torch::NoGradGuard no_grad;
  EXPECT_THROW(net->forward(torch::zeros({1, 3, 64, 64}), torch::zeros({1, 3, 64, 96})), igev::Error);
  EXPECT_THROW(net->forward(torch::zeros({1, 1, 64, 64}), torch::zeros({1, 1, 64, 64})), igev::Error);
}

// ---- Parity.

TEST_F(IGEVStereoParity, CaseAEveryIntermediate) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_a, "fixtures/igev_stereo/case_a.pt");
  IGEVStereoOptions options;
  options.iterations = 6;
  IGEVStereo net = LoadNet(weights, options);
  const TensorMap fx = core::LoadTensorFile(case_a);
  torch::NoGradGuard no_grad;
  IGEVStereoTrace trace;
  const IGEVStereoOutput out = net->forward(fx.at("left"), fx.at("right"), /*test_mode=*/false, &trace);
  int compared = 0;
  for (const auto& [name, expected] : fx) {
    if (name.rfind("hook.", 0) != 0) continue;
    ASSERT_TRUE(trace.count(name)) << "no intermediate recorded for " << name;
    ExpectClose(name, trace.at(name), expected, kIntermediateTol, /*relative=*/true);
    ++compared;
  }
  EXPECT_EQ(compared, 39);
  ExpectClose("init_disp", out.init_disparity, fx.at("init_disp"), kDisparityTol, false);
  ASSERT_EQ(out.disparities.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    ExpectClose("pred_" + std::to_string(i), out.disparities[i], fx.at("pred_" + std::to_string(i)), kDisparityTol, false);
  }
  // Test mode: only the last prediction, the same numbers.
  const IGEVStereoOutput test = net->forward(fx.at("left"), fx.at("right"));
  ASSERT_EQ(test.disparities.size(), 1u);
  EXPECT_FALSE(test.init_disparity.defined());
  ExpectClose("test_mode_out", test.disparity, fx.at("test_mode_out"), kDisparityTol, false);
  EXPECT_EQ(test.disparity_quarter.sizes(), (std::vector<int64_t>{1, 1, 32, 40}));
}

TEST_F(IGEVStereoParity, CaseAReferencePathsWithoutSpeedUps) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_a, "fixtures/igev_stereo/case_a.pt");
  IGEVStereoOptions options;
  options.iterations = 6;
  options.volume_mode = VolumeMode::kReference;
  options.channels_last = false;
  options.fused_gru = false;
  IGEVStereo net = LoadNet(weights, options);
  const TensorMap fx = core::LoadTensorFile(case_a);
  torch::NoGradGuard no_grad;
  const IGEVStereoOutput out = net->forward(fx.at("left"), fx.at("right"));
  ExpectClose("test_mode_out", out.disparity, fx.at("test_mode_out"), kDisparityTol, false);
}

TEST_F(IGEVStereoParity, CaseBOutputs) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_stereo/case_b.pt");
  IGEVStereoOptions options;
  options.iterations = 3;
  options.keep_all_iterations = true;
  IGEVStereo net = LoadNet(weights, options);
  const TensorMap fx = core::LoadTensorFile(case_b);
  torch::InferenceMode inference;
  const IGEVStereoOutput out = net->forward(fx.at("left"), fx.at("right"));
  ASSERT_EQ(out.disparities.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    ExpectClose("pred_" + std::to_string(i), out.disparities[i], fx.at("pred_" + std::to_string(i)), kDisparityTol, false);
  }
  ExpectClose("test_mode_out", out.disparity, fx.at("test_mode_out"), kDisparityTol, false);
  // The default path runs the update block on oneDNN's Winograd kernel where the build has it; the
  // direct convolutions give the same numbers to rounding, but not bit for bit (so it did run).
  if (core::WinogradAvailable() && TestOnCpu()) {
    IGEVStereoOptions direct_options = options;
    direct_options.winograd = false;
    IGEVStereo direct = LoadNet(weights, direct_options);
    const IGEVStereoOutput d = direct->forward(fx.at("left"), fx.at("right"));
    ExpectClose("test_mode_out (direct convolutions)", d.disparity, fx.at("test_mode_out"), kDisparityTol, false);
    EXPECT_FALSE(d.disparity.equal(out.disparity)) << "the Winograd path did not change a single bit: did it run?";
  }
  // Train-mode output of an eval-mode network gives the initial disparity as well.
  const IGEVStereoOutput train_out = net->forward(fx.at("left"), fx.at("right"), /*test_mode=*/false);
  ExpectClose("init_disp", train_out.init_disparity, fx.at("init_disp"), kDisparityTol, false);
}

// ---- Opt-in inference modes (IGEVStereoOptions.bf16, adaptive_threshold).

// bf16 against float32 on case_b (random fixture weights, 3 iterations), in full-resolution
// pixels. Measured on an AVX512-BF16 CPU: max 0.37, mean 0.10 px (bf16 keeps 8 bits of mantissa:
// a 1/4-resolution disparity of 32..64 is rounded to 0.25, i.e. 1 px at full resolution, wherever
// it enters a bf16 convolution). The tolerances leave a margin of about 3×; a broken cast (a
// float32 kernel reading bf16, the autocast state left on) is several px or more.
constexpr double kBf16MaxTol = 1.0;   // px, max over pixels
constexpr double kBf16MeanTol = 0.3;  // px, mean over pixels

TEST_F(IGEVStereoParity, Bf16IsCloseToFloat32AndNotANoOp) {
  if (!TestOnCpu()) {
    GTEST_SKIP() << "IGEVStereoOptions.bf16 is CPU autocast (per stage) and does nothing on CUDA; igev_bench_stereo "
                    "--bf16 --device cuda measures CUDA bf16 autocast";
  }
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_stereo/case_b.pt");
  const TensorMap fx = core::LoadTensorFile(case_b);
  IGEVStereoOptions options;
  options.iterations = 3;
  IGEVStereo fp32 = LoadNet(weights, options);
  options.bf16 = true;
  IGEVStereo bf16 = LoadNet(weights, options);
  torch::InferenceMode inference;
  const IGEVStereoOutput a = bf16->forward(fx.at("left"), fx.at("right"));
  EXPECT_FALSE(at::autocast::is_cpu_enabled()) << "the autocast state must be restored";
  const IGEVStereoOutput b = fp32->forward(fx.at("left"), fx.at("right"));
  ExpectClose("fp32 after bf16", b.disparity, fx.at("test_mode_out"), kDisparityTol, false);
  EXPECT_EQ(a.disparity.scalar_type(), torch::kFloat32);
  EXPECT_EQ(a.disparity_quarter.scalar_type(), torch::kFloat32);
  const torch::Tensor diff = (a.disparity - b.disparity).abs();
  const double max_diff = diff.max().item<double>(), mean_diff = diff.mean().item<double>();
  std::cerr << "bf16 vs fp32: disparity max " << max_diff << " mean " << mean_diff << " px\n";
  EXPECT_GT(max_diff, 0.0) << "bf16 must change the numbers (else it is not running)";
  EXPECT_LE(max_diff, kBf16MaxTol);
  EXPECT_LE(mean_diff, kBf16MeanTol);
}

TEST_F(IGEVStereoParity, AdaptiveIterations) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_stereo/case_b.pt");
  const TensorMap fx = core::LoadTensorFile(case_b);
  // Networks are loaded outside InferenceMode (the fused GRU tracks parameter versions).
  IGEVStereoOptions options;
  options.iterations = 3;
  options.adaptive_min_iterations = 1;
  IGEVStereo off = LoadNet(weights, options);  // threshold 0: the fixed path
  options.adaptive_threshold = 1e-12;          // below every update: the test runs, never stops
  IGEVStereo tiny = LoadNet(weights, options);
  options.adaptive_threshold = 1e9;
  IGEVStereo huge = LoadNet(weights, options);
  options.adaptive_threshold = 0;
  options.iterations = 1;
  IGEVStereo one = LoadNet(weights, options);
  torch::InferenceMode inference;
  auto run = [&](IGEVStereo& net) { return net->forward(fx.at("left"), fx.at("right")); };
  const IGEVStereoOutput o = run(off), t = run(tiny), h = run(huge), n1 = run(one);
  EXPECT_EQ(o.iterations_run, 3);
  ExpectClose("test_mode_out", o.disparity, fx.at("test_mode_out"), kDisparityTol, false);
  EXPECT_GT(o.last_mean_update, 0.0);
  EXPECT_EQ(t.iterations_run, 3);
  EXPECT_TRUE(torch::equal(t.disparity, o.disparity) && torch::equal(t.disparity_quarter, o.disparity_quarter))
      << "an adaptive test that never fires must leave the fixed result exactly";
  EXPECT_EQ(h.iterations_run, 1) << "a huge threshold stops at the minimum";
  EXPECT_TRUE(torch::equal(h.disparity, n1.disparity)) << "stopping after 1 iteration gives the 1-iteration result";
  IGEVStereoOptions bad;
  bad.adaptive_threshold = -1;
  EXPECT_THROW(bad.Check(), igev::Error);
}

// A size that is not a multiple of 32 is padded inside exactly as pad → model → unpad of the
// authors' demo with InputPadder (replicate, split [w//2, w−w//2, h//2, h−h//2]).
TEST_F(IGEVStereoParity, InternalPaddingEqualsTheDemoPath) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_stereo/case_b.pt");
  IGEVStereoOptions options;
  options.iterations = 2;
  IGEVStereo net = LoadNet(weights, options);
  const TensorMap fx = core::LoadTensorFile(case_b);
  torch::NoGradGuard no_grad;
  // 96×256 cropped to 83×229: pad 13 rows (6 top, 7 bottom) and 27 columns (13 left, 14 right).
  const torch::Tensor left = fx.at("left").narrow(2, 5, 83).narrow(3, 11, 229);
  const torch::Tensor right = fx.at("right").narrow(2, 5, 83).narrow(3, 11, 229);
  const torch::Tensor out = net->forward(left, right).disparity;
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{1, 1, 83, 229}));
  auto pad = [](const torch::Tensor& x) { return F::pad(x, F::PadFuncOptions({13, 14, 6, 7}).mode(torch::kReplicate)); };
  const torch::Tensor padded = net->forward(pad(left), pad(right)).disparity;
  ASSERT_EQ(padded.sizes(), (std::vector<int64_t>{1, 1, 96, 256}));
  // CUDA: 1e-4 (the same padded numbers reach the network from a cropped view and from a fresh
  // tensor, in other memory layouts, which can change a kernel's summation order).
  EXPECT_LE(MaxAbsDiff(out, padded.narrow(2, 6, 83).narrow(3, 13, 229)), DeviceTol(1e-5, 1e-4));
  EXPECT_TRUE(torch::isfinite(out).all().item<bool>());
}

TEST_F(IGEVStereoParity, WrongCheckpointFailsWithNamedKeys) {
  IGEV_SHARED_OR_SKIP(mvs_weights, "fixtures/igev_mvs/weights.ckpt");
  IGEVStereo net;
  try {
    core::LoadStateDictStrict(*net, core::LoadCheckpoint(mvs_weights, "module."), mvs_weights);
    FAIL() << "the MVS checkpoint must not load into IGEV-Stereo";
  } catch (const igev::Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("weights.ckpt"), std::string::npos) << message;
    EXPECT_NE(message.find("cnet.conv1.weight"), std::string::npos) << "a missing stereo key is named";
    EXPECT_NE(message.find("conv_hidden_1.weight"), std::string::npos) << "an unexpected MVS key is named";
    EXPECT_NE(message.find("update_block.encoder.convc1.weight"), std::string::npos) << "a shape mismatch is named";
  }
}

// One training step of the authors' train_stereo.py on case_b's inputs (train mode, 3 iterations):
// sequence_loss, backward, clip_grad_norm_(1.0).
TEST_F(IGEVStereoParity, TrainingStepMatchesTheReference) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_b_path, "fixtures/igev_stereo/case_b.pt");
  IGEV_SHARED_OR_SKIP(step_path, "fixtures/igev_stereo/train_step.pt");
  const TensorMap inputs = core::LoadTensorFile(case_b_path);
  const TensorMap fx = core::LoadTensorFile(step_path);
  IGEVStereoOptions options;
  options.iterations = 3;
  IGEVStereo net = LoadNet(weights, options);
  net->train();
  const IGEVStereoOutput out = net->forward(inputs.at("left"), inputs.at("right"), /*test_mode=*/false);
  ASSERT_EQ(out.disparities.size(), 3u);
  // sequence_loss: valid = (valid >= 0.5) & (|gt| < 192); smooth L1 (β = 1) on the initial
  // disparity + Σ γ'^(N−1−i)·mean L1, γ' = 0.9^(15/(N−1)).
  const torch::Tensor gt = Dev(fx.at("disp_gt"));
  const torch::Tensor valid = ((Dev(fx.at("valid")) >= 0.5) & (gt.abs().squeeze(1) < 192)).unsqueeze(1);
  torch::Tensor loss = F::smooth_l1_loss(out.init_disparity.masked_select(valid), gt.masked_select(valid));
  const int n = static_cast<int>(out.disparities.size());
  const double gamma = std::pow(0.9, 15.0 / (n - 1));
  for (int i = 0; i < n; ++i) {
    loss = loss + std::pow(gamma, n - 1 - i) * (out.disparities[i] - gt).abs().masked_select(valid).mean();
  }
  // CUDA: 5x, as the parity bounds.
  EXPECT_NEAR(loss.item<double>(), fx.at("loss").item<double>(), DeviceTol(1e-4, 5e-4) * fx.at("loss").item<double>());
  loss.backward();
  // Aliased parameters once, as PyTorch's model.parameters().
  const double norm = torch::nn::utils::clip_grad_norm_(UniqueParameters(*net), 1.0);
  const double expected_norm = fx.at("grad_norm_before_clip").item<double>();
  EXPECT_NEAR(norm, expected_norm, DeviceTol(1e-3, 5e-3) * expected_norm);
  // Tolerances. The gradients of the parameters far from the loss, upstream of the train-mode
  // BatchNorms and of the volume lookups (the six below), carry about 1% float32 noise: the same
  // step run here in float32 and in float64 differs by 0.4–0.9% of their max on exactly these
  // (and by <= 2e-4 on the others), so the float32 reference cannot be matched closer. For them
  // the max error is bounded at 3% and the direction must agree (cosine >= 0.999); the others
  // must match within 2e-3 of their max.
  const std::vector<std::string> noisy = {"feature.conv_stem.weight", "cnet.conv1.weight",
                                          "cnet.layer1.0.conv1.weight", "corr_stem.conv.weight", "desc.weight",
                                          "update_block.encoder.convc1.weight"};
  int checked = 0;
  const auto params = net->named_parameters();
  for (const auto& [name, expected] : fx) {
    if (name.rfind("grad.", 0) != 0) continue;
    const std::string param = name.substr(5);
    const torch::Tensor* p = params.find(param);
    ASSERT_NE(p, nullptr) << name;
    ASSERT_TRUE(p->grad().defined()) << name;
    const torch::Tensor g = Host(p->grad()).to(torch::kFloat64).flatten(), e = expected.to(torch::kFloat64).flatten();
    const double scale = e.abs().max().item<double>();
    const bool is_noisy = std::find(noisy.begin(), noisy.end(), param) != noisy.end();
    // CUDA: the quiet gradients' 2e-3 becomes 1e-2 (5x); the noisy ones' 3e-2 is their float32 noise already.
    EXPECT_LE(MaxAbsDiff(g, e), (is_noisy ? 3e-2 : DeviceTol(2e-3, 1e-2)) * scale + 1e-9) << name;
    const double cosine = (g * e).sum().item<double>() / (g.norm().item<double>() * e.norm().item<double>());
    EXPECT_GE(cosine, 0.999) << name;
    ++checked;
  }
  EXPECT_EQ(checked, 13);
  const auto buffers = net->named_buffers();
  const torch::Tensor* mean = buffers.find("cost_agg.conv1.0.bn.running_mean");
  const torch::Tensor* var = buffers.find("cost_agg.conv1.0.bn.running_var");
  ASSERT_TRUE(mean != nullptr && var != nullptr);
  EXPECT_LE(MaxAbsDiff(*mean, fx.at("running_mean_after.cost_agg.conv1.0.bn")), kIntermediateTol);
  EXPECT_LE(MaxAbsDiff(*var, fx.at("running_var_after.cost_agg.conv1.0.bn")), kIntermediateTol);
}

// ---- The shipped model on the test device.

// The shipped model (data/models/igev_stereo.ckpt, 8 iterations) on the test device against the
// same model on the CPU of this process, and against a reference file written on another machine's
// CPU (IGEV_DEVICE_REFERENCE_DIR/igev_stereo_shipped.pt; with IGEV_WRITE_DEVICE_REFERENCE=1 on CPU
// this test writes it). The pair: a blob texture and the same texture shifted by 7 px (as
// shipped_model_test.cc), 128x192. Tolerances: max 0.05 px, mean 0.005 px; trained weights on a
// smooth pair keep rounding differences near 1e-3 px, a structural difference on one device (a
// CPU-only kernel with a wrong CUDA fallback) shows as pixels. On CPU against this process the
// numbers are the same bits and the comparison is skipped.
TEST_F(IGEVStereoParity, ShippedModelOnTestDeviceMatchesCpu) {
  const std::string weights = JoinPath(testing::SourceDir(), "data/models/igev_stereo.ckpt");
  if (!FileExists(weights)) GTEST_SKIP() << "no shipped model at " << weights;
  const std::string ref_path = testing::DeviceReferencePath("igev_stereo_shipped.pt");
  const bool write = testing::WritingDeviceReference();
  if (write) {
    ASSERT_TRUE(TestOnCpu() && !ref_path.empty()) << "write references on CPU, with IGEV_DEVICE_REFERENCE_DIR";
  }
  const int64_t h = 128, w = 192, d = 7;
  torch::manual_seed(0);
  torch::Tensor noise = F::interpolate(
      torch::rand({1, 3, h / 4, (w + d) / 4}),
      F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w + d}).mode(torch::kBicubic).align_corners(false));
  noise = (noise.clamp(0, 1) * 255).round();
  torch::Tensor left = noise.narrow(3, 0, w).contiguous(), right = noise.narrow(3, d, w).contiguous();
  TensorMap reference;
  if (!write && !ref_path.empty() && FileExists(ref_path)) {
    reference = testing::LoadTensors(ref_path);
    left = reference.at("left");
    right = reference.at("right");
  }
  IGEVStereoOptions options;
  options.iterations = 8;
  IGEVStereo net = LoadNet(weights, options);  // on the test device
  IGEVStereo cpu_net{nullptr};
  if (!TestOnCpu()) {
    cpu_net = IGEVStereo(options);
    core::LoadStateDictStrict(*cpu_net, core::LoadCheckpoint(weights, "module."), weights);
    cpu_net->eval();
  }
  torch::InferenceMode inference;
  const torch::Tensor disparity = Host(net->forward(left, right).disparity);
  ASSERT_TRUE(torch::isfinite(disparity).all().item<bool>());
  const float median = disparity.narrow(2, 8, h - 16).narrow(3, 16, w - 32).median().item<float>();
  EXPECT_NEAR(median, static_cast<float>(d), 0.5f) << "median disparity of the shifted pair";
  if (write) {
    testing::SaveTensors(ref_path, {{"left", left}, {"right", right}, {"disparity", disparity}});
    std::cerr << "wrote the device reference " << ref_path << "\n";
    return;
  }
  auto compare = [&](const std::string& against, const torch::Tensor& expected) {
    const torch::Tensor diff = (disparity - expected.to(torch::kFloat32)).abs();
    const double max_diff = diff.max().item<double>(), mean_diff = diff.mean().item<double>();
    std::cerr << "device parity igev_stereo shipped model on " << testing::TestDeviceName() << " against " << against
              << ": disparity max " << max_diff << " mean " << mean_diff << " px\n";
    EXPECT_LE(max_diff, 0.05) << against;
    EXPECT_LE(mean_diff, 0.005) << against;
  };
  if (!TestOnCpu()) compare("the CPU of this process", cpu_net->forward(left, right).disparity);
  if (!reference.empty()) compare(ref_path, reference.at("disparity"));
}

}  // namespace
}  // namespace igev::stereo
