// Parity of the IGEV-MVS port with the authors' PyTorch code, on CPU in float32, against
// ../shared/fixtures/igev_mvs (see its README): strict checkpoint loading, every recorded
// intermediate of case_a within 1e-4·max(1, max|x|), final outputs within 1e-4 absolute, case_b,
// the timm 0.5.4 stem variant, and a wrong checkpoint rejected with named keys.
//
// IGEV_TEST_DEVICE=cuda runs the networks on the GPU (tests/test_device.h: TF32 off, cuDNN
// deterministic) with the CUDA tolerances below, and the shipped model on the GPU against the same
// model on the CPU (ShippedModelOnTestDeviceMatchesCpu). CPU runs are unchanged.
#include <ATen/autocast_mode.h>
#include <torch/torch.h>

#include <algorithm>
#include <map>
#include <iostream>
#include <string>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "stereo/core/winograd_conv.h"
#include "tests/parity_testing.h"
#include "tests/test_device.h"
#include "tests/testing.h"

namespace igev::mvs {
namespace {

using TensorMap = std::map<std::string, torch::Tensor>;
using testing::DeviceTol;
using testing::ExpectClose;
using testing::Host;
using testing::MaxAbsDiff;
using testing::TestOnCpu;

// Tolerances: the CPU values are the parity bounds above. The CUDA values are 5x those. The port's
// CPU path already differs from the authors' CPU run in summation order (oneDNN against PyTorch's
// kernels, the Winograd update block) and stays well inside 1e-4 (the tests print the worst
// diff/tolerance ratio). On CUDA, with TF32 off (test_device.h), every convolution is float32 but
// cuDNN picks its algorithm by heuristics (implicit GEMM, FFT or Winograd, all float32, with
// per-layer rounding up to ~1e-5 relative instead of ~1e-6), and cuBLAS / the CUDA reductions
// (softmax, norms) add in other orders; through ~40 layers and the GRU iterations that stays below
// 5e-4 of the index range, while a wrong operation (padding, a missing activation, a swapped view)
// moves the outputs by 1e-2 or more.
const double kTol = DeviceTol(1e-4, 5e-4);           // intermediates (relative) and index outputs (absolute)
const double kTimmTol = DeviceTol(1e-5, 1e-4);       // the timm 0.5.4 variant; the variants differ by ~5e-4

// A fixture tensor on the test device (the network moves its inputs itself; the loss terms of the
// training step need it).
torch::Tensor Dev(const torch::Tensor& t) { return t.to(testing::TestDevice()); }

IGEVMVS LoadNet(const std::string& weights, const IGEVMVSOptions& options = IGEVMVSOptions()) {
  IGEVMVS net(options);
  core::LoadStateDictStrict(*net, core::LoadCheckpoint(weights, "module."), weights);
  net->eval();
  if (!TestOnCpu()) net->to(testing::TestDevice());
  return net;
}

class IGEVMVSParity : public testing::ParityTest {
 protected:
  void SetUp() override {
    ParityTest::SetUp();
    core::EnableCachingCpuAllocator();
  }
};

TEST_F(IGEVMVSParity, CaseAEveryIntermediate) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_a, "fixtures/igev_mvs/case_a.pt");
  IGEVMVSOptions options;
  options.iterations = 4;
  IGEVMVS net = LoadNet(weights, options);
  const TensorMap fx = core::LoadTensorFile(case_a);
  torch::NoGradGuard no_grad;
  IGEVMVSTrace trace;
  const IGEVMVSOutput out = net->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"),
                                         fx.at("depth_max"), /*test_mode=*/false, &trace);
  int compared = 0;
  for (const auto& [name, expected] : fx) {
    if (name.rfind("hook.", 0) != 0) continue;
    ASSERT_TRUE(trace.count(name)) << "no intermediate recorded for " << name;
    ExpectClose(name, trace.at(name), expected, kTol, /*relative=*/true);
    ++compared;
  }
  EXPECT_EQ(compared, 46);  // every hook.* entry of case_a.pt
  ExpectClose("disp_init", out.init_index, fx.at("disp_init"), kTol, false);
  ASSERT_EQ(out.indices.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ExpectClose("pred_" + std::to_string(i), out.indices[i], fx.at("pred_" + std::to_string(i)), kTol, false);
  }
  // Test mode returns the last prediction only, the same numbers.
  const IGEVMVSOutput test = net->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"), fx.at("depth_max"));
  ASSERT_EQ(test.indices.size(), 1u);
  ExpectClose("test_mode_out", test.index, fx.at("test_mode_out"), kTol, false);
  // Depth and confidence are consistent with the index.
  const torch::Tensor depth = test.depth;
  EXPECT_GE(depth.min().item<float>(), 425.f * 0.99f);
  EXPECT_LE(depth.max().item<float>(), 935.f * 1.01f);
  EXPECT_GE(test.confidence.min().item<float>(), 0.f);
  EXPECT_LE(test.confidence.max().item<float>(), 1.f);
}

TEST_F(IGEVMVSParity, CaseAReferenceCostVolumeWithDepthChunks) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_a, "fixtures/igev_mvs/case_a.pt");
  IGEVMVSOptions options;
  options.iterations = 4;
  options.cost_volume = CostVolumeMode::kReference;
  options.depth_chunk = 16;
  options.channels_last = false;
  options.fused_gru = false;
  IGEVMVS net = LoadNet(weights, options);
  const TensorMap fx = core::LoadTensorFile(case_a);
  torch::NoGradGuard no_grad;
  const IGEVMVSOutput out = net->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"), fx.at("depth_max"));
  ExpectClose("test_mode_out", out.index, fx.at("test_mode_out"), kTol, false);
}

TEST_F(IGEVMVSParity, CaseBOutputs) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_mvs/case_b.pt");
  IGEVMVSOptions options;
  options.iterations = 4;
  options.keep_all_iterations = true;
  IGEVMVS net = LoadNet(weights, options);
  const TensorMap fx = core::LoadTensorFile(case_b);
  torch::InferenceMode inference;
  const IGEVMVSOutput out = net->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"), fx.at("depth_max"));
  ExpectClose("disp_init", out.init_index, fx.at("disp_init"), kTol, false);
  ASSERT_EQ(out.indices.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ExpectClose("pred_" + std::to_string(i), out.indices[i], fx.at("pred_" + std::to_string(i)), kTol, false);
  }
  ExpectClose("test_mode_out", out.index, fx.at("test_mode_out"), kTol, false);
  // The default path runs the update block on oneDNN's Winograd kernel where the build has it; the
  // direct convolutions give the same numbers to rounding, but not bit for bit (so it did run).
  if (core::WinogradAvailable() && TestOnCpu()) {
    options.winograd = false;
    IGEVMVS direct = LoadNet(weights, options);
    const IGEVMVSOutput d = direct->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"), fx.at("depth_max"));
    ExpectClose("test_mode_out (direct convolutions)", d.index, fx.at("test_mode_out"), kTol, false);
    EXPECT_FALSE(d.index.equal(out.index)) << "the Winograd path did not change a single bit: did it run?";
  }
}

TEST_F(IGEVMVSParity, Timm054StemVariantIsSelectableAndDistinct) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_mvs_timm054/case_b.pt");
  const TensorMap fx = core::LoadTensorFile(case_b);
  IGEVMVSOptions options;
  options.iterations = 4;
  options.stem_activation = core::StemActivation::kNone;
  IGEVMVS timm054 = LoadNet(weights, options);
  options.stem_activation = core::StemActivation::kReLU6;
  IGEVMVS relu6 = LoadNet(weights, options);
  torch::NoGradGuard no_grad;
  auto run = [&](IGEVMVS& net) {
    return net->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"), fx.at("depth_max")).index;
  };
  const torch::Tensor expected = fx.at("test_mode_out");
  const torch::Tensor a = run(timm054);
  EXPECT_LE(MaxAbsDiff(a, expected), kTimmTol) << "the timm 0.5.4 variant must match its fixture";
  EXPECT_GT(MaxAbsDiff(run(relu6), expected), kTimmTol)
      << "the default (ReLU6) variant must not match the timm 0.5.4 fixture";
}

// ---- Opt-in inference modes (IGEVMVSOptions.bf16, adaptive_threshold).

// bf16 against float32 on case_a (random fixture weights, 4 iterations), in depth samples
// (normalised index × 63). Measured on an AVX512-BF16 CPU: max 0.018, mean 0.0041 samples (depth
// max 0.14 of 425..935). The tolerances leave a margin of 5× (other ISAs round bf16 in other
// orders); a broken cast (a float32 kernel reading bf16, the autocast state left on) is O(1) or more.
constexpr double kBf16IndexMaxTol = 0.1;    // depth samples, max over pixels
constexpr double kBf16IndexMeanTol = 0.02;  // depth samples, mean over pixels

TEST_F(IGEVMVSParity, Bf16IsCloseToFloat32AndNotANoOp) {
  if (!TestOnCpu()) {
    GTEST_SKIP() << "IGEVMVSOptions.bf16 is CPU autocast (per stage) and does nothing on CUDA; igev_bench_mvs --bf16 "
                    "--device cuda measures CUDA bf16 autocast";
  }
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_a, "fixtures/igev_mvs/case_a.pt");
  const TensorMap fx = core::LoadTensorFile(case_a);
  IGEVMVSOptions options;
  options.iterations = 4;
  IGEVMVS fp32 = LoadNet(weights, options);
  options.bf16 = true;
  IGEVMVS bf16 = LoadNet(weights, options);
  torch::InferenceMode inference;
  auto run = [&](IGEVMVS& net) {
    return net->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"), fx.at("depth_max"));
  };
  const IGEVMVSOutput a = run(bf16);
  EXPECT_FALSE(at::autocast::is_cpu_enabled()) << "the autocast state must be restored";
  const IGEVMVSOutput b = run(fp32);
  ExpectClose("fp32 after bf16", b.index, fx.at("test_mode_out"), kTol, false);
  for (const torch::Tensor* t : {&a.index, &a.depth, &a.confidence, &a.init_index, &a.index_quarter}) {
    EXPECT_EQ(t->scalar_type(), torch::kFloat32);
  }
  const torch::Tensor diff = (a.index - b.index).abs() * (options.num_samples - 1);
  const double max_diff = diff.max().item<double>(), mean_diff = diff.mean().item<double>();
  std::cerr << "bf16 vs fp32: index max " << max_diff << " mean " << mean_diff << " samples; depth max "
            << (a.depth - b.depth).abs().max().item<double>() << "\n";
  EXPECT_GT(max_diff, 0.0) << "bf16 must change the numbers (else it is not running)";
  EXPECT_LE(max_diff, kBf16IndexMaxTol);
  EXPECT_LE(mean_diff, kBf16IndexMeanTol);
  EXPECT_TRUE(torch::isfinite(a.depth).all().item<bool>());
}

TEST_F(IGEVMVSParity, AdaptiveIterations) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_mvs/case_b.pt");
  const TensorMap fx = core::LoadTensorFile(case_b);
  // Networks are loaded outside InferenceMode (the fused GRU tracks parameter versions).
  IGEVMVSOptions options;
  options.iterations = 4;
  options.adaptive_min_iterations = 2;
  IGEVMVS off = LoadNet(weights, options);  // threshold 0: the fixed path
  options.adaptive_threshold = 1e-12;       // below every update: the test runs, never stops
  IGEVMVS tiny = LoadNet(weights, options);
  options.adaptive_threshold = 1e9;
  IGEVMVS huge = LoadNet(weights, options);
  options.adaptive_threshold = 0;
  options.iterations = 2;
  IGEVMVS two = LoadNet(weights, options);
  torch::InferenceMode inference;
  auto run = [&](IGEVMVS& net) {
    return net->forward(fx.at("imgs"), fx.at("proj_level_2"), fx.at("depth_min"), fx.at("depth_max"));
  };
  const IGEVMVSOutput o = run(off), t = run(tiny), h = run(huge), w = run(two);
  EXPECT_EQ(o.iterations_run, 4);
  ExpectClose("test_mode_out", o.index, fx.at("test_mode_out"), kTol, false);
  EXPECT_GT(o.last_mean_update, 0.0);
  EXPECT_EQ(t.iterations_run, 4);
  EXPECT_TRUE(torch::equal(t.index, o.index) && torch::equal(t.depth, o.depth) && torch::equal(t.confidence, o.confidence))
      << "an adaptive test that never fires must leave the fixed result exactly";
  EXPECT_EQ(h.iterations_run, 2) << "a huge threshold stops at the minimum";
  EXPECT_TRUE(torch::equal(h.index, w.index) && torch::equal(h.depth, w.depth))
      << "stopping after 2 iterations gives the 2-iteration result";
  IGEVMVSOptions bad;
  bad.adaptive_threshold = -1;
  EXPECT_THROW(bad.Check(), igev::Error);
  bad.adaptive_threshold = 0;
  bad.adaptive_min_iterations = 0;
  EXPECT_THROW(bad.Check(), igev::Error);
}

TEST_F(IGEVMVSParity, WrongCheckpointFailsWithNamedKeys) {
  IGEV_SHARED_OR_SKIP(stereo_weights, "fixtures/igev_stereo/weights.pth");
  IGEVMVS net;
  try {
    core::LoadStateDictStrict(*net, core::LoadCheckpoint(stereo_weights, "module."), stereo_weights);
    FAIL() << "the stereo checkpoint must not load into IGEV-MVS";
  } catch (const igev::Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("weights.pth"), std::string::npos) << message;
    EXPECT_NE(message.find("conv_hidden_1.weight"), std::string::npos) << "a missing MVS key is named";
    EXPECT_NE(message.find("cnet."), std::string::npos) << "an unexpected stereo key is named";
    EXPECT_NE(message.find("update_block.encoder.convc1.weight"), std::string::npos) << "a shape mismatch is named";
  }
}

TEST_F(IGEVMVSParity, TrainingStepMatchesTheReference) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_b_path, "fixtures/igev_mvs/case_b.pt");
  IGEV_SHARED_OR_SKIP(step_path, "fixtures/igev_mvs/train_step.pt");
  const TensorMap inputs = core::LoadTensorFile(case_b_path);
  const TensorMap fx = core::LoadTensorFile(step_path);
  IGEVMVSOptions options;
  options.iterations = 4;
  options.channels_last = false;  // NCHW, as the Python run: the closest rounding (see below)
  IGEVMVS net = LoadNet(weights, options);
  net->train();
  const torch::Tensor dmin = inputs.at("depth_min"), dmax = inputs.at("depth_max");
  const IGEVMVSOutput out = net->forward(inputs.at("imgs"), inputs.at("proj_level_2"), dmin, dmax, /*test_mode=*/false);
  // The authors' sequence_loss: L1 on the initial index + γ-weighted L1 over the iterations, γ' = 0.9^(15/(N−1)).
  const torch::Tensor mask = Dev(fx.at("mask")) > 0.5;
  const torch::Tensor gt = DepthToIndex(Dev(fx.at("depth_gt")), dmin, dmax);
  auto l1 = [&](const torch::Tensor& pred) { return (pred - gt).abs().masked_select(mask).mean(); };
  const int n = static_cast<int>(out.indices.size());
  const double gamma = std::pow(0.9, 15.0 / (n - 1));
  torch::Tensor loss = l1(out.init_index);
  for (int i = 0; i < n; ++i) loss = loss + std::pow(gamma, n - 1 - i) * l1(out.indices[i]);
  EXPECT_NEAR(loss.item<float>(), fx.at("loss").item<float>(), kTol);
  loss.backward();
  const double norm = torch::nn::utils::clip_grad_norm_(net->parameters(), 1.0);
  // CUDA: 5x, as kTol (the norm sums every gradient, so it moves with their float32 rounding).
  EXPECT_NEAR(norm, fx.at("grad_norm_before_clip").item<double>(),
              DeviceTol(2e-3, 1e-2) * fx.at("grad_norm_before_clip").item<double>());
  // Tolerance: training-mode gradients are discontinuous in the rounding. The view weight is a max
  // over an almost uniform softmax (all weights ≈ 1/64), so the depth that receives its gradient
  // flips with 1e-7 changes; L1's sign and batch-statistics BatchNorm do the rest. Switching this
  // port between NCHW and channels-last convolutions alone moves these gradients by 1–7% (L2),
  // while a structural error (a missing detach, a wrong branch) changes them by O(1). So: every
  // clipped gradient within 10% relative L2 error and 3% in norm.
  int checked = 0;
  for (const auto& [name, expected] : fx) {
    if (name.rfind("grad.", 0) != 0) continue;
    const std::string param = name.substr(5);
    torch::Tensor grad;
    for (const auto& p : net->named_parameters()) {
      if (p.key() == param) grad = p.value().grad();
    }
    ASSERT_TRUE(grad.defined()) << param << " has no gradient";
    const torch::Tensor g = Host(grad);
    const double rel_l2 = ((g - expected).norm() / expected.norm()).item<double>();
    const double norm_ratio = (g.norm() / expected.norm()).item<double>();
    EXPECT_LE(rel_l2, 0.10) << param;
    EXPECT_NEAR(norm_ratio, 1.0, 0.03) << param;
    ++checked;
  }
  EXPECT_EQ(checked, 17);
  // BatchNorm running statistics after the step.
  for (const auto& b : net->named_buffers()) {
    if (b.key() == "cost_agg.conv1.0.bn.running_mean") {
      EXPECT_LE(MaxAbsDiff(b.value(), fx.at("running_mean_after.cost_agg.conv1.0.bn")), kTol);
    }
    if (b.key() == "cost_agg.conv1.0.bn.running_var") {
      EXPECT_LE(MaxAbsDiff(b.value(), fx.at("running_var_after.cost_agg.conv1.0.bn")), kTol);
    }
  }
}

// ---- The shipped model on the test device.

// A fronto-parallel textured plane at depth 4 seen by five cameras on a row (x = 0, +-b, +-2b):
// each view is the texture shifted by 6 px per step, so the images need no resampling. Images in
// [-1, 1] (1,5,3,128,160), level-2 projections, depth range 2..8.
TensorMap PlaneScene() {
  namespace F = torch::nn::functional;
  const int64_t h = 128, w = 160, step = 6;
  const double f = 128, cx = (w - 1) / 2.0, cy = (h - 1) / 2.0, z = 4, b = step * z / f;
  torch::manual_seed(0);
  const int64_t tw = w + 4 * step;
  const torch::Tensor texture =
      F::interpolate(torch::rand({1, 3, h / 4, tw / 4}),
                     F::InterpolateFuncOptions().size(std::vector<int64_t>{h, tw}).mode(torch::kBicubic).align_corners(false))
          .clamp(0, 1);
  const std::vector<int64_t> ks = {0, 1, -1, 2, -2};
  std::vector<torch::Tensor> images;
  torch::Tensor proj = torch::eye(4, torch::kFloat64).repeat({1, static_cast<int64_t>(ks.size()), 1, 1});
  for (size_t v = 0; v < ks.size(); ++v) {
    // Camera v at x = k b sees the plane's point of reference pixel u at u - k·step: view(u) = ref(u + k·step).
    images.push_back(texture.narrow(3, 2 * step + ks[v] * step, w)[0] * 2 - 1);
    // Level 2: K / 4 (rows 0-1) times [I | t], t = (-k b, 0, 0).
    proj[0][v][0][0] = f / 4;
    proj[0][v][0][2] = cx / 4;
    proj[0][v][0][3] = f / 4 * -(ks[v] * b);
    proj[0][v][1][1] = f / 4;
    proj[0][v][1][2] = cy / 4;
  }
  return {{"imgs", torch::stack(images).unsqueeze(0).to(torch::kFloat32).contiguous()},
          {"proj_level_2", proj.to(torch::kFloat32)},
          {"depth_min", torch::tensor({2.f})},
          {"depth_max", torch::tensor({8.f})}};
}

// The shipped model (data/models/igev_mvs.ckpt, 8 iterations) on the test device against the same
// model on the CPU of this process, and against a reference file written on another machine's CPU
// (IGEV_DEVICE_REFERENCE_DIR/igev_mvs_shipped.pt; with IGEV_WRITE_DEVICE_REFERENCE=1 on CPU this
// test writes it). Tolerances, in depth samples (index x 63): max 0.1, mean 0.01; trained weights on
// a smooth scene keep rounding differences near 1e-3 samples, a structural difference on one device
// (a CPU-only kernel with a wrong CUDA fallback) shows as whole samples. On CPU against this
// process, the numbers are the same bits and the comparison is skipped.
TEST_F(IGEVMVSParity, ShippedModelOnTestDeviceMatchesCpu) {
  const std::string weights = JoinPath(testing::SourceDir(), "data/models/igev_mvs.ckpt");
  if (!FileExists(weights)) GTEST_SKIP() << "no shipped model at " << weights;
  const std::string ref_path = testing::DeviceReferencePath("igev_mvs_shipped.pt");
  const bool write = testing::WritingDeviceReference();
  if (write) {
    ASSERT_TRUE(TestOnCpu() && !ref_path.empty()) << "write references on CPU, with IGEV_DEVICE_REFERENCE_DIR";
  }
  TensorMap scene = PlaneScene(), reference;
  if (!write && !ref_path.empty() && FileExists(ref_path)) {
    reference = testing::LoadTensors(ref_path);
    for (const char* key : {"imgs", "proj_level_2", "depth_min", "depth_max"}) scene[key] = reference.at(key);
  }
  IGEVMVSOptions options;
  options.iterations = 8;
  IGEVMVS net = LoadNet(weights, options);  // on the test device
  IGEVMVS cpu_net{nullptr};
  if (!TestOnCpu()) {
    cpu_net = IGEVMVS(options);
    core::LoadStateDictStrict(*cpu_net, core::LoadCheckpoint(weights, "module."), weights);
    cpu_net->eval();
  }
  torch::InferenceMode inference;
  auto run = [&](IGEVMVS& n) {
    return n->forward(scene.at("imgs"), scene.at("proj_level_2"), scene.at("depth_min"), scene.at("depth_max"));
  };
  const IGEVMVSOutput out = run(net);
  const torch::Tensor index = Host(out.index), confidence = Host(out.confidence), depth = Host(out.depth);
  ASSERT_TRUE(torch::isfinite(depth).all().item<bool>());
  EXPECT_GE(depth.min().item<float>(), 2.f * 0.99f);
  EXPECT_LE(depth.max().item<float>(), 8.f * 1.01f);
  // The plane is at depth 4: the trained model finds it away from the borders the outer views miss.
  const float median = depth[0][0].narrow(0, 16, 96).narrow(1, 32, 96).median().item<float>();
  EXPECT_NEAR(median, 4.f, 0.2f) << "median depth of the plane";
  if (write) {
    TensorMap file = scene;
    file["index"] = index;
    file["confidence"] = confidence;
    testing::SaveTensors(ref_path, file);
    std::cerr << "wrote the device reference " << ref_path << "\n";
    return;
  }
  const double samples = options.num_samples - 1;
  auto compare = [&](const std::string& against, const torch::Tensor& expected_index,
                     const torch::Tensor& expected_confidence) {
    const torch::Tensor d = (index - expected_index.to(torch::kFloat32)).abs() * samples;
    const double max_diff = d.max().item<double>(), mean_diff = d.mean().item<double>();
    const double conf_diff = MaxAbsDiff(confidence, expected_confidence);
    std::cerr << "device parity igev_mvs shipped model on " << testing::TestDeviceName() << " against " << against
              << ": index max " << max_diff << " mean " << mean_diff << " depth samples, confidence max " << conf_diff
              << "\n";
    EXPECT_LE(max_diff, 0.1) << against;
    EXPECT_LE(mean_diff, 0.01) << against;
    EXPECT_LE(conf_diff, 0.02) << against;
  };
  if (!TestOnCpu()) {
    const IGEVMVSOutput cpu_out = run(cpu_net);
    compare("the CPU of this process", cpu_out.index, cpu_out.confidence);
  }
  if (!reference.empty()) compare(ref_path, reference.at("index"), reference.at("confidence"));
}

}  // namespace
}  // namespace igev::mvs
