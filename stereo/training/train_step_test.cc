// One IGEV-Stereo training step against the authors' code (../shared/fixtures/igev_stereo/train_step.pt):
// the loss, the total gradient norm before clipping, the clipped gradients of the named parameters
// and a BatchNorm's running statistics after the step (train mode: batch statistics, momentum 0.1).
//
// Tolerances: loss within 2e-5 relative, running statistics within 1e-5 absolute, gradient norm
// 1e-4, gradients by relative L2 error 0.03 and cosine 0.999 per tensor (measured worst 1.3%,
// feature.conv_stem).
#include <torch/torch.h>

#include <cmath>
#include <cstdlib>

#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "stereo/igev_stereo.h"
#include "tests/testing.h"
#include "training/losses.h"
#include "training/optimizer.h"
#include "training/train_step_testing.h"

namespace igev::training {
namespace {

using testing::CompareStep;
using testing::TensorMap;
using testing::Tolerances;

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

}  // namespace
}  // namespace igev::training
