// One training step against the authors' code (../shared/fixtures/igev_*/train_step.pt): the loss,
// the total gradient norm before clipping, the clipped gradients of the named parameters and a
// BatchNorm's running statistics after the step (train mode: batch statistics, momentum 0.1).
//
// Tolerances (see Tolerances below): loss within 1e-4 (MVS, measured 4.1e-5) / 2e-5 (stereo) relative, running statistics within 1e-5
// absolute; gradients by relative L2 error and cosine per tensor. MVS: norm 1e-3, gradients 0.15 /
// cosine 0.99 (0.02 for the heads), because this random-weight step is ill-conditioned (measured:
// worst tensor update_block.encoder.convc1 at 9.7% vs the reference and 9.4% between our own
// channels-last and contiguous runs; the heads at <= 1.1%). Stereo: norm 1e-4, gradients 0.03 /
// cosine 0.999 (measured worst 1.3%, feature.conv_stem).
#include <torch/torch.h>

#include <cstdlib>
#include <iostream>
#include <algorithm>
#include <map>
#include <string>

#include "mvs/igev_mvs.h"
#include "mvs/training/losses.h"
#include "mvs/training/optimizer.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "tests/testing.h"
#ifdef IGEV_HAVE_STEREO_NET
#include "stereo/igev_stereo.h"
#endif

namespace igev::training {
namespace {

using TensorMap = std::map<std::string, torch::Tensor>;

torch::Tensor FindParameter(const NamedParameters& params, const std::string& name) {
  for (const auto& [n, p] : params) {
    if (n == name) return p;
  }
  return torch::Tensor();
}

torch::Tensor FindBuffer(torch::nn::Module& module, const std::string& name) {
  for (const auto& b : module.named_buffers(true)) {
    if (b.key() == name) return b.value();
  }
  return torch::Tensor();
}

struct Tolerances {
  double loss_rel = 2e-5;       // the loss
  double norm_rel = 1e-3;       // total gradient norm before clipping
  double grad_rel_l2 = 0.15;    // ||g - g_ref|| / ||g_ref|| per named gradient
  double grad_min_cos = 0.99;   // cosine(g, g_ref) per named gradient
  std::vector<std::string> tight;  // gradients held to tight_rel_l2
  double tight_rel_l2 = 0.02;
};

// Compares the step's results with the fixture; returns the number of gradients compared.
int CompareStep(const TensorMap& fx, torch::nn::Module& net, const NamedParameters& params, double loss, double norm,
                const Tolerances& tol) {
  const double ref_loss = fx.at("loss").item<double>();
  const double ref_norm = fx.at("grad_norm_before_clip").item<double>();
  EXPECT_NEAR(loss, ref_loss, tol.loss_rel * std::abs(ref_loss)) << "loss";
  EXPECT_NEAR(norm, ref_norm, tol.norm_rel * std::abs(ref_norm)) << "gradient norm before clipping";
  int compared = 0;
  if (const char* dump = std::getenv("IGEV_DUMP_GRADS")) {
    // Diagnostics: every clipped gradient of this step as a plain tensor dict.
    ckpt::NamedTensors records;
    for (const auto& [n, p] : params) {
      if (p.grad().defined()) records.emplace_back("grad." + n, core::FromTorch(p.grad()));
    }
    ckpt::WriteTensorDict(dump, records);
  }
  for (const auto& [key, expected] : fx) {
    if (key.rfind("grad.", 0) == 0) {
      const std::string name = key.substr(5);
      const torch::Tensor p = FindParameter(params, name);
      EXPECT_TRUE(p.defined()) << "no parameter " << name;
      if (!p.defined()) continue;
      EXPECT_TRUE(p.grad().defined()) << name << " has no gradient";
      if (!p.grad().defined()) continue;
      const torch::Tensor g = p.grad().to(torch::kFloat64);
      const torch::Tensor r = expected.to(torch::kFloat64);
      const double rel_l2 = ((g - r).norm() / r.norm()).item<double>();
      const double cos = ((g * r).sum() / (g.norm() * r.norm())).item<double>();
      const bool tight = std::find(tol.tight.begin(), tol.tight.end(), name) != tol.tight.end();
      EXPECT_LE(rel_l2, tight ? tol.tight_rel_l2 : tol.grad_rel_l2) << key << " (cosine " << cos << ")";
      EXPECT_GE(cos, tol.grad_min_cos) << key;
      ++compared;
    } else if (key.rfind("running_mean_after.", 0) == 0 || key.rfind("running_var_after.", 0) == 0) {
      const bool mean = key.rfind("running_mean_after.", 0) == 0;
      const std::string module = key.substr(key.find('.') + 1);
      const torch::Tensor b = FindBuffer(net, module + (mean ? ".running_mean" : ".running_var"));
      EXPECT_TRUE(b.defined()) << "no buffer for " << key;
      if (!b.defined()) continue;
      const double diff = (b - expected).abs().max().item<double>();
      EXPECT_LE(diff, 1e-5) << key << ": max |diff| " << diff;
    }
  }
  return compared;
}

TEST(TrainStepParity, Mvs) {
  core::SetNumThreads();
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_mvs/case_b.pt");
  IGEV_SHARED_OR_SKIP(train_step, "fixtures/igev_mvs/train_step.pt");
  const TensorMap in = core::LoadTensorFile(case_b);
  const TensorMap fx = core::LoadTensorFile(train_step);
  mvs::IGEVMVSOptions options;
  options.iterations = 4;
  options.channels_last = std::getenv("IGEV_CONTIGUOUS") == nullptr;
  mvs::IGEVMVS net(options);
  core::LoadStateDictStrict(*net, core::LoadCheckpoint(weights, "module."), weights);
  net->train(true);
  const mvs::IGEVMVSOutput out =
      net->forward(in.at("imgs"), in.at("proj_level_2"), in.at("depth_min"), in.at("depth_max"), /*test_mode=*/false);
  ASSERT_EQ(out.indices.size(), 4u);
  const torch::Tensor loss = MvsSequenceLoss(out.init_index, out.indices, fx.at("depth_gt"), fx.at("mask"),
                                             in.at("depth_min"), in.at("depth_max"));
  const NamedParameters params = UniqueNamedParameters(*net);
  loss.backward();
  const double norm = ClipGradNorm(params, 1.0);
  // The gradients upstream of PixelViewWeight's max over a near-uniform softmax (random weights)
  // and of the train-mode BatchNorms of tiny maps are ill-conditioned: our channels-last and
  // contiguous layouts differ from each other by as much (cosine ~0.996 on the worst tensor) as
  // either does from the reference. The heads not behind those paths are held tighter.
  Tolerances tol;
  tol.loss_rel = 1e-4;  // measured 4.1e-5
  tol.tight = {"spx.0.weight", "spx_gru.0.weight", "update_block.disp_head.conv2.weight",
               "cost_agg.conv1_up.conv.weight"};
  EXPECT_EQ(CompareStep(fx, *net, params, loss.item<double>(), norm, tol), 17);
  // After clipping the total norm is 1 (the reference norm is far above it).
  double total = 0;
  for (const auto& [name, p] : params) {
    if (p.grad().defined()) total += p.grad().pow(2).sum().item<double>();
  }
  EXPECT_NEAR(std::sqrt(total), 1.0, 1e-4);
}

#ifdef IGEV_HAVE_STEREO_NET
TEST(TrainStepParity, Stereo) {
  core::SetNumThreads();
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_stereo/case_b.pt");
  IGEV_SHARED_OR_SKIP(train_step, "fixtures/igev_stereo/train_step.pt");
  const TensorMap in = core::LoadTensorFile(case_b);
  const TensorMap fx = core::LoadTensorFile(train_step);
  stereo::IGEVStereoOptions options;
  options.iterations = 3;
  options.channels_last = std::getenv("IGEV_CONTIGUOUS") == nullptr;
  stereo::IGEVStereo net(options);
  core::LoadStateDictStrict(*net, core::LoadCheckpoint(weights, "module."), weights);
  // The fixture is model.train() without freeze_bn: every BatchNorm on batch statistics.
  net->train(true);
  const stereo::IGEVStereoOutput out = net->forward(in.at("left"), in.at("right"), /*test_mode=*/false);
  ASSERT_EQ(out.disparities.size(), 3u);
  const torch::Tensor loss = StereoSequenceLoss(out.init_disparity, out.disparities, fx.at("disp_gt"), fx.at("valid"));
  const NamedParameters params = UniqueNamedParameters(*net);
  loss.backward();
  const double norm = ClipGradNorm(params, 1.0);
  Tolerances tol;
  tol.norm_rel = 1e-4;
  tol.grad_rel_l2 = 0.03;
  tol.grad_min_cos = 0.999;
  EXPECT_EQ(CompareStep(fx, *net, params, loss.item<double>(), norm, tol), 13);
}
#endif

}  // namespace
}  // namespace igev::training
