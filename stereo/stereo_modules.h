// IGEV-Stereo-only pieces (Python: IGEV-Stereo/core/extractor.py ResidualBlock and
// MultiBasicEncoder, core/submodule.py build_gwc_volume and disparity_regression, core/geometry.py
// Combined_Geo_Encoding_Volume, core/utils/utils.py InputPadder). The layers shared with IGEV-MVS
// live in stereo/core. Semantics: ../shared/docs/igev_reference.md §4 and §7.
//
// Conventions: h×w is the 1/4-resolution grid of the (padded) input; disparities are positive, in
// pixels of the grid they live on, and a left pixel x matches the right pixel x − d.
#pragma once

#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <vector>

#include "stereo/core/fast_ops.h"

namespace igev::stereo {

// ResidualBlock(in, out, norm_fn='batch', stride) of the context network: conv1 3×3 (stride, bias)
// → norm1 → ReLU → conv2 3×3 (bias) → norm2 → ReLU, shortcut downsample = [Conv2d 1×1 stride
// (bias), norm3] when stride ≠ 1 or in ≠ out; out = ReLU(x + y). norm3 and downsample.1 are the
// same BatchNorm2d, registered under both names (both appear in the authors' state_dict).
// In eval mode without autograd the BatchNorms are folded into the convolutions (same numbers up
// to rounding, one pass less per norm).
class ResidualBlockImpl : public torch::nn::Module {
 public:
  ResidualBlockImpl(int64_t in_planes, int64_t planes, int64_t stride = 1);
  torch::Tensor forward(const torch::Tensor& x);

  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::BatchNorm2d norm1{nullptr}, norm2{nullptr}, norm3{nullptr};
  torch::nn::Sequential downsample{nullptr};  // null when the shortcut is the identity

 private:
  torch::nn::Conv2d downsample_conv_{nullptr};  // = downsample[0] (not registered twice)
  core::FoldedConvBatchNorm fold1_, fold2_, fold3_;
};
TORCH_MODULE(ResidualBlock);

// The three (or fewer) levels of MultiBasicEncoder's output: for each GRU level (1/4, 1/8, 1/16) the
// pair [hidden-state head, context head] before tanh / relu, each (B, 128, H/2^k, W/2^k).
using ContextLevels = std::vector<std::array<torch::Tensor, 2>>;

// MultiBasicEncoder(output_dim=[hidden_dims, context_dims], norm_fn='batch', downsample=2): the
// context network on the left image (B,3,H,W) in [-1, 1]. conv1 7×7 3→64 stride 1 (full
// resolution) + BN + ReLU, layer1 (64, s1), layer2 (96, s2), layer3 (128, s2) → 1/4, layer4 → 1/8,
// layer5 → 1/16; outputs04/08 = [ResidualBlock(128,128), Conv2d 3×3], outputs16 = Conv2d 3×3.
// Registration order as Python (norm1 before conv1). forward returns num_layers levels.
class MultiBasicEncoderImpl : public torch::nn::Module {
 public:
  // hidden_dims / context_dims as in the Python arguments ([128]*3 for the released models).
  MultiBasicEncoderImpl(std::array<int64_t, 3> hidden_dims, std::array<int64_t, 3> context_dims);
  ContextLevels forward(const torch::Tensor& x, int num_layers = 3);

  torch::nn::BatchNorm2d norm1{nullptr};
  torch::nn::Conv2d conv1{nullptr};
  torch::nn::Sequential layer1{nullptr}, layer2{nullptr}, layer3{nullptr}, layer4{nullptr}, layer5{nullptr};
  torch::nn::ModuleList outputs04{nullptr}, outputs08{nullptr}, outputs16{nullptr};

 private:
  core::FoldedConvBatchNorm fold1_;
};
TORCH_MODULE(MultiBasicEncoder);

// build_gwc_volume(left, right, max_disp, num_groups): V[b,g,d,y,x] = mean over the C/G channels of
// group g of left[c,y,x]·right[c,y,x−d] for x ≥ d, 0 for x < d. left/right (B,C,h,w), C divisible
// by num_groups. Returns (B, G, max_disp, h, w) contiguous. Differentiable (a loop over d, as the
// Python code).
torch::Tensor BuildGwcVolumeReference(const torch::Tensor& left, const torch::Tensor& right, int64_t max_disp,
                                      int64_t num_groups);
// The same volume from a CPU kernel (float32, no autograd): one pass over the features, no
// per-disparity temporaries. Equal to the reference up to float rounding.
torch::Tensor BuildGwcVolumeFused(const torch::Tensor& left, const torch::Tensor& right, int64_t max_disp,
                                  int64_t num_groups);

// disparity_regression(prob (B,D,h,w), D): Σ_d d·prob_d → (B,1,h,w).
torch::Tensor DisparityRegression(const torch::Tensor& prob);

// Combined_Geo_Encoding_Volume(match_left, match_right, geo_volume, num_levels, radius).
// Built from the float32 matching features (B,C,h,w) and the geometry encoding volume G
// (B,Cg,D,h,w): the all-pairs correlation init_corr[b,y,x1,x2] = Σ_c L[c,y,x1]·R[c,y,x2] (a sum,
// not a mean), and per pixel 1-D pyramids of both (level i+1 = average of pairs of level i).
// Lookup(disp (B,1,h,w) at 1/4 resolution): for each level i and k = −r..r, G sampled at
// disp/2^i + k (Cg·(2r+1) values, channel-major c·(2r+1)+k) then init_corr sampled at
// x/2^i − disp/2^i + k, linear interpolation with zeros outside. Output (B, L·(2r+1)·(Cg+1), h, w)
// float32 in channels-last memory, in the order [G l0, corr l0, G l1, corr l1, ...].
class CombinedGeoEncodingVolume {
 public:
  CombinedGeoEncodingVolume(const torch::Tensor& match_left, const torch::Tensor& match_right,
                            const torch::Tensor& geo_volume, int64_t num_levels = 2, int64_t radius = 4);

  // fused: a CPU kernel (float32, no autograd, disp detached anyway); otherwise the differentiable
  // gather-based path (gradients reach both volumes, not disp). Both agree to float rounding.
  torch::Tensor operator()(const torch::Tensor& disp, bool fused) const;

  // Channels of a lookup: num_levels·(2r+1)·(Cg+1).
  int64_t channels() const { return num_levels_ * (2 * radius_ + 1) * (geo_channels_ + 1); }
  // The all-pairs correlation (B, h, w, w), for tests.
  const torch::Tensor& init_corr() const { return init_corr_pyramid_[0]; }

 private:
  torch::Tensor LookupReference(const torch::Tensor& disp) const;
  torch::Tensor LookupFused(const torch::Tensor& disp) const;

  int64_t num_levels_, radius_;
  int64_t batch_, height_, width_, geo_channels_;
  std::vector<torch::Tensor> geo_pyramid_;        // (B·h·w, Cg, D/2^i), contiguous
  std::vector<torch::Tensor> init_corr_pyramid_;  // (B·h·w, w/2^i), contiguous
};

// InputPadder(dims, mode='sintel', divis_by=32) of the authors' demo/evaluation: replicate padding
// to the next multiple of `divis_by`, split [w//2, w − w//2, h//2, h − h//2] (left, right, top,
// bottom), e.g. KITTI 375×1242 → top 4, bottom 5, left 3, right 3.
class InputPadder {
 public:
  InputPadder(int64_t height, int64_t width, int64_t divis_by = 32);
  // (B,C,H,W) → (B,C,H+top+bottom,W+left+right), replicate padding. Checks the size.
  torch::Tensor Pad(const torch::Tensor& x) const;
  // Crops a padded (..., H', W') map back to (..., H, W).
  torch::Tensor Unpad(const torch::Tensor& x) const;
  bool IsIdentity() const { return left_ == 0 && right_ == 0 && top_ == 0 && bottom_ == 0; }
  int64_t left() const { return left_; }
  int64_t right() const { return right_; }
  int64_t top() const { return top_; }
  int64_t bottom() const { return bottom_; }
  int64_t padded_height() const { return height_ + top_ + bottom_; }
  int64_t padded_width() const { return width_ + left_ + right_; }

 private:
  int64_t height_, width_;
  int64_t left_, right_, top_, bottom_;
};

}  // namespace igev::stereo
