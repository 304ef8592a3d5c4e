// The default model shipped in data/models/ (data/README.md, model card): it must stay loadable
// strictly, stored as float16 that widens exactly, and find the depth of a scene it has never seen:
// a textured slanted plane seen by a row of five cameras (small baselines, as a rectified sequence),
// with a depth range three times wider than the plane's. An untrained network fails the bounds.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "io/base/file_util.h"
#include "io/checkpoint/torch_archive.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "tests/testing.h"

namespace igev::mvs {
namespace {

namespace F = torch::nn::functional;

// A texture a matcher can lock onto: noise at two scales, upsampled bicubically, (1, 3, h, w) in 0..255.
torch::Tensor Texture(int64_t h, int64_t w) {
  torch::manual_seed(0);
  auto up = [&](int64_t factor) {
    return F::interpolate(torch::rand({1, 3, h / factor, w / factor}),
                          F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w}).mode(torch::kBicubic).align_corners(false));
  };
  return (0.6 * up(2) + 0.4 * up(8)).clamp(0, 1) * 255;
}

// The texture seen through the homography H (3x3, reference pixel -> view pixel): view(x') =
// texture(H^-1 x'), bilinear, reflected at the borders (as cv::warpPerspective with BORDER_REFLECT).
torch::Tensor Warp(const torch::Tensor& texture, const torch::Tensor& H) {
  const int64_t h = texture.size(2), w = texture.size(3);
  const torch::Tensor Hinv = torch::inverse(H);
  const torch::Tensor ys = torch::arange(h, torch::kFloat64).view({h, 1}).expand({h, w});
  const torch::Tensor xs = torch::arange(w, torch::kFloat64).view({1, w}).expand({h, w});
  const torch::Tensor pix = torch::stack({xs, ys, torch::ones_like(xs)}, -1).view({-1, 3});  // (hw, 3)
  const torch::Tensor src = pix.matmul(Hinv.t());
  const torch::Tensor sx = src.select(1, 0) / src.select(1, 2), sy = src.select(1, 1) / src.select(1, 2);
  // align_corners=True: -1 and 1 are the centres of the corner pixels.
  const torch::Tensor grid =
      torch::stack({sx / (w - 1) * 2 - 1, sy / (h - 1) * 2 - 1}, -1).view({1, h, w, 2}).to(torch::kFloat32);
  return F::grid_sample(texture, grid,
                        F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kReflection).align_corners(true));
}

TEST(ShippedModel, LoadsStrictlyAndFindsASlantedPlane) {
  const std::string path = JoinPath(testing::SourceDir(), "data/models/igev_mvs.ckpt");
  if (!FileExists(path)) GTEST_SKIP() << "no shipped model at " << path;
  core::SetNumThreads();
  const core::NamedTorchTensors tensors = core::LoadCheckpoint(path, "module.");
  int64_t half = 0;
  for (const auto& [name, t] : tensors) half += t.scalar_type() == torch::kFloat16;
  EXPECT_GT(half, 400) << "the shipped file is stored as float16 (model card)";
  // It recommends a working size 1.5 times the one under --max-image-size, which igev_mvs and
  // igev_eval_mvs apply without --scale (model card: better on tsukuba, the demo and the statue).
  const ckpt::InferenceDefaults defaults = ckpt::ReadInferenceDefaults(path);
  ASSERT_EQ(defaults.size(), 1u);
  EXPECT_EQ(defaults[0], (std::pair<std::string, double>("input_scale", 1.5)));
  IGEVMVSOptions options;
  options.iterations = 16;
  IGEVMVS net(options);
  core::LoadStateDictStrict(*net, tensors, path);  // throws naming every bad key
  EXPECT_EQ(core::NotLoadedExactly(*net, tensors), std::vector<std::string>{}) << "float16 not widened exactly";
  net->eval();

  // Reference camera: K with f = 160 on 160x224; the plane Z = z0 + s X (depth 3 at the left edge,
  // 5 at the right). Views at x = 0, +-b, +-2b with b = 0.3 (disparity 9.6 to 16 px a step, as the
  // tsukuba row's near half; below about 5 px a step the model overestimates disparity, model card).
  const int h = 160, w = 224;
  const double f = 160, cx = (w - 1) / 2.0, cy = (h - 1) / 2.0, b = 0.3;
  const double z_left = 3, z_right = 5;
  // Z = z0 + s X with X = u Z, u = (x - cx) / f: the depth at column x is z0 / (1 - s u); s and z0
  // from the two edge depths.
  const double u_left = (0 - cx) / f, u_right = (w - 1 - cx) / f;
  const double s = (z_left - z_right) / (z_left * u_left - z_right * u_right);
  const double z0 = z_left * (1 - s * u_left);
  const torch::Tensor K = torch::tensor({f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0}, torch::kFloat64).view({3, 3});
  const torch::Tensor n = torch::tensor({-s, 0.0, 1.0}, torch::kFloat64).view({1, 3});  // n . X = z0 on the plane
  const torch::Tensor texture = Texture(h, w);
  const std::vector<double> offsets = {0, b, -b, 2 * b, -2 * b};
  std::vector<torch::Tensor> images;
  torch::Tensor proj = torch::eye(4, torch::kFloat64).repeat({1, static_cast<int64_t>(offsets.size()), 1, 1});
  for (size_t v = 0; v < offsets.size(); ++v) {
    // Camera v sits at x = offsets[v]: X_v = X + t with t = (-offset, 0, 0); the plane maps the
    // reference pixels to camera v's by H = K (I + t n^T / z0) K^-1.
    const torch::Tensor t = torch::tensor({-offsets[v], 0.0, 0.0}, torch::kFloat64).view({3, 1});
    const torch::Tensor H = K.matmul(torch::eye(3, torch::kFloat64) + t.matmul(n) / z0).matmul(torch::inverse(K));
    images.push_back(Warp(texture, H)[0] * (2.0 / 255.0) - 1.0);
    // Level-2 projection: K / 4 (rows 0-1) times [I | t].
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) proj[0][v][r][c] = K[r][c].item<double>() / 4;
      proj[0][v][r][3] = K[r][0].item<double>() / 4 * -offsets[v];
    }
  }
  torch::InferenceMode inference;
  const IGEVMVSOutput out =
      net->forward(torch::stack(images).unsqueeze(0).to(torch::kFloat32), proj.to(torch::kFloat32),
                   torch::tensor({2.f}), torch::tensor({8.f}), /*test_mode=*/true);
  ASSERT_EQ(out.depth.sizes(), (std::vector<int64_t>{1, 1, h, w}));
  const torch::Tensor depth = out.depth[0][0];
  ASSERT_TRUE(depth.isfinite().all().item<bool>());
  // Ground truth, judged away from the 16-pixel borders the outer views do not see.
  torch::Tensor gt = torch::empty({h, w});
  for (int x = 0; x < w; ++x) gt.select(1, x).fill_(z0 / (1 - s * (x - cx) / f));
  using torch::indexing::Slice;
  const torch::Tensor rel = ((depth - gt).abs() / gt).index({Slice(16, h - 16), Slice(32, w - 32)});
  const double median = rel.median().item<double>();
  const double within_5pct = (rel < 0.05).to(torch::kFloat64).mean().item<double>();
  std::cout << "slanted plane: median relative depth error " << median << ", within 5% " << within_5pct << "\n";
  // The bounds hold for a model trained on rows of cameras (docs/benchmarks.md has the figures); a
  // model never trained on them misses them by far, an untrained network by tens of percent.
  EXPECT_LT(median, 0.04) << "median relative depth error";
  EXPECT_GT(within_5pct, 0.85) << "share of pixels within 5% of the plane's depth";
}

}  // namespace
}  // namespace igev::mvs
