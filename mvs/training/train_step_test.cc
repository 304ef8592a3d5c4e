// One IGEV-MVS training step against the authors' code (../shared/fixtures/igev_mvs/train_step.pt):
// the loss, the total gradient norm before clipping, the clipped gradients of the named parameters
// and a BatchNorm's running statistics after the step (train mode: batch statistics, momentum 0.1).
//
// Tolerances: loss within 1e-4 relative (measured 4.1e-5), running statistics within 1e-5
// absolute, gradient norm 1e-3, gradients by relative L2 error 0.15 and cosine 0.99 per tensor
// (0.02 for the heads), because this random-weight step is ill-conditioned (measured: worst tensor
// update_block.encoder.convc1 at 9.7% vs the reference and 9.4% between our own channels-last and
// contiguous runs; the heads at <= 1.1%).
#include <torch/torch.h>

#include <cmath>
#include <cstdlib>

#include "mvs/igev_mvs.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "tests/testing.h"
#include "training/losses.h"
#include "training/optimizer.h"
#include "training/train_step_testing.h"

namespace igev::training {
namespace {

using testing::CompareStep;
using testing::TensorMap;
using testing::Tolerances;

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

}  // namespace
}  // namespace igev::training
