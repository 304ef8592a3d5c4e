// The default stereo model shipped in data/models/ (data/README.md, model card): it must stay
// loadable strictly, stored as float16 that widens exactly, and find the disparity of a textured
// pair shifted by a known amount.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "io/base/file_util.h"
#include "io/checkpoint/torch_archive.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "stereo/igev_stereo.h"
#include "tests/testing.h"

namespace igev::stereo {
namespace {

TEST(ShippedStereoModel, LoadsStrictlyAndFindsAShift) {
  const std::string path = JoinPath(testing::SourceDir(), "data/models/igev_stereo.ckpt");
  if (!FileExists(path)) GTEST_SKIP() << "no shipped model at " << path;
  core::SetNumThreads();
  const core::NamedTorchTensors tensors = core::LoadCheckpoint(path, "module.");
  int64_t half = 0;
  for (const auto& [name, t] : tensors) half += t.scalar_type() == torch::kFloat16;
  EXPECT_GT(half, 300) << "the shipped file is stored as float16 (model card)";
  // It recommends running at twice the input size, which igev_stereo applies without --scale.
  const ckpt::InferenceDefaults defaults = ckpt::ReadInferenceDefaults(path);
  ASSERT_EQ(defaults.size(), 1u);
  EXPECT_EQ(defaults[0], (std::pair<std::string, double>("input_scale", 2.0)));
  IGEVStereoOptions options;
  options.iterations = 8;
  IGEVStereo net(options);
  core::LoadStateDictStrict(*net, tensors, path);  // throws naming every bad key
  EXPECT_EQ(core::NotLoadedExactly(*net, tensors), std::vector<std::string>{}) << "float16 not widened exactly";
  net->eval();
  torch::InferenceMode inference;
  // A blob texture (noise blurred to a few pixels, 0..255) and the right view as the left one
  // shifted by a constant disparity.
  torch::manual_seed(0);
  const int64_t h = 96, w = 160, d = 7;
  torch::Tensor noise = torch::rand({1, 3, h / 4, (w + d) / 4});
  noise = torch::nn::functional::interpolate(
      noise, torch::nn::functional::InterpolateFuncOptions()
                 .size(std::vector<int64_t>{h, w + d})
                 .mode(torch::kBicubic)
                 .align_corners(false));
  noise = (noise.clamp(0, 1) * 255).round();
  // left(x) = noise(x) and right(x) = noise(x + d), so right(x - d) = left(x): a positive disparity d.
  const torch::Tensor left = noise.narrow(3, 0, w).contiguous();
  const torch::Tensor right = noise.narrow(3, d, w).contiguous();
  ASSERT_TRUE(torch::equal(right.narrow(3, 0, w - d), left.narrow(3, d, w - d))) << "right(x - d) = left(x)";
  const IGEVStereoOutput out = net->forward(left, right);
  ASSERT_EQ(out.disparity.sizes(), (std::vector<int64_t>{1, 1, h, w}));
  EXPECT_TRUE(out.disparity.isfinite().all().item<bool>());
  // Away from the borders (the leftmost d columns have no match).
  const torch::Tensor inner = out.disparity.narrow(2, 8, h - 16).narrow(3, 16, w - 32);
  const float median = inner.median().item<float>();
  const float within_1px = ((inner - static_cast<float>(d)).abs() < 1).to(torch::kFloat32).mean().item<float>();
  EXPECT_NEAR(median, static_cast<float>(d), 0.5f);
  EXPECT_GT(within_1px, 0.8f) << "median " << median;
}

}  // namespace
}  // namespace igev::stereo
