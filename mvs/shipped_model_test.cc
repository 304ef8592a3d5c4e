// The default model shipped in data/models/ (data/README.md, model card): it must stay loadable
// strictly, stored as float16 that widens exactly, and produce depths inside the requested range.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "io/base/file_util.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "tests/testing.h"

namespace igev::mvs {
namespace {

TEST(ShippedModel, LoadsStrictlyAndRuns) {
  const std::string path = JoinPath(testing::SourceDir(), "data/models/igev_mvs.ckpt");
  if (!FileExists(path)) GTEST_SKIP() << "no shipped model at " << path;
  core::SetNumThreads();
  const core::NamedTorchTensors tensors = core::LoadCheckpoint(path, "module.");
  int64_t half = 0;
  for (const auto& [name, t] : tensors) half += t.scalar_type() == torch::kFloat16;
  EXPECT_GT(half, 400) << "the shipped file is stored as float16 (model card)";
  IGEVMVSOptions options;
  options.iterations = 4;
  IGEVMVS net(options);
  core::LoadStateDictStrict(*net, tensors, path);  // throws naming every bad key
  EXPECT_EQ(core::NotLoadedExactly(*net, tensors), std::vector<std::string>{}) << "float16 not widened exactly";
  net->eval();
  torch::InferenceMode inference;
  torch::manual_seed(0);
  const int64_t views = 3, h = 64, w = 96;
  const torch::Tensor images = torch::rand({1, views, 3, h, w}) * 2 - 1;
  // A fronto-parallel rig: sources shifted sideways, K of the input at 1/4 resolution.
  torch::Tensor proj = torch::eye(4).repeat({1, views, 1, 1});
  for (int64_t v = 0; v < views; ++v) {
    proj[0][v][0][0] = proj[0][v][1][1] = 100.0 / 4;
    proj[0][v][0][2] = w / 8.0;
    proj[0][v][1][2] = h / 8.0;
    proj[0][v][0][3] = -0.1 * static_cast<double>(v) * 100.0 / 4;
  }
  const IGEVMVSOutput out = net->forward(images, proj, torch::tensor({2.f}), torch::tensor({8.f}));
  ASSERT_EQ(out.depth.sizes(), (std::vector<int64_t>{1, 1, h, w}));
  EXPECT_TRUE(out.depth.isfinite().all().item<bool>());
  EXPECT_GE(out.depth.min().item<float>(), 2.f * (1 - 1e-4f));
  EXPECT_LE(out.depth.max().item<float>(), 8.f * (1 + 1e-4f));
}

}  // namespace
}  // namespace igev::mvs
