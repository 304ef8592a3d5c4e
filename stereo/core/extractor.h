// The IGEV feature network (Python: IGEV-MVS/core/submodule.py and IGEV-Stereo/core/igev_stereo.py,
// class Feature): timm's mobilenetv2_100 backbone (conv_stem, bn1, blocks[0..5]) with timm's
// parameter names, and the IGEV decoder (deconv32_16, deconv16_8, deconv8_4, conv4). See
// ../shared/docs/igev_reference.md §2.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "stereo/core/submodule.h"

namespace igev::core {

// What follows bn1 of the backbone stem.
enum class StemActivation {
  kReLU6,  // timm >= 0.6 (bn1 is BatchNormAct2d) and IGEV-Stereo's act1 under timm 0.5.4. Default.
  kNone,   // IGEV-MVS's code under timm 0.5.4 (act1 deleted, bn1 a plain BatchNorm2d).
};
// "relu6" / "none" (throws on anything else) and back.
StemActivation ParseStemActivation(const std::string& name);
std::string StemActivationName(StemActivation activation);

// timm DepthwiseSeparableConv (stage 0 of mobilenetv2_100): conv_dw 3×3 depthwise → bn1 → ReLU6 →
// conv_pw 1×1 → bn2 (no activation); residual only if stride 1 and in == out (not in mobilenetv2_100).
class DepthwiseSeparableConvImpl : public torch::nn::Module {
 public:
  DepthwiseSeparableConvImpl(int64_t in, int64_t out, int64_t stride);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  bool residual_;
  torch::nn::Conv2d conv_dw{nullptr}, conv_pw{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
};
TORCH_MODULE(DepthwiseSeparableConv);

// timm InvertedResidual (exp ratio 6): conv_pw 1×1 → bn1 → ReLU6 → conv_dw 3×3 dw stride s → bn2 →
// ReLU6 → conv_pwl 1×1 → bn3, plus the input when stride 1 and in == out.
class InvertedResidualImpl : public torch::nn::Module {
 public:
  InvertedResidualImpl(int64_t in, int64_t out, int64_t stride, int64_t expansion = 6);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  bool residual_;
  torch::nn::Conv2d conv_pw{nullptr}, conv_dw{nullptr}, conv_pwl{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr}, bn3{nullptr};
};
TORCH_MODULE(InvertedResidual);

struct FeatureOptions {
  // Activation after the stem's bn1 (see StemActivation). IGEV-Stereo needs kReLU6.
  StemActivation stem_activation = StemActivation::kReLU6;
};

// Feature: input (N, 3, H, W) images in [-1, 1] with H, W multiples of 32 (IGEV-MVS flattens its
// (B, V, ...) views into N = B·V before calling it; forward5d does that). Returns
// [x4 (N,48,H/4,W/4), x8 (N,64,H/8,W/8), x16 (N,192,H/16,W/16), x32 (N,160,H/32,W/32)] where x32 is
// the raw backbone output and the others come from the IN decoder.
class FeatureImpl : public torch::nn::Module {
 public:
  explicit FeatureImpl(const FeatureOptions& options = FeatureOptions());
  std::vector<torch::Tensor> forward(const torch::Tensor& x);
  // IGEV-MVS form: x (B, V, 3, H, W) → the same list with each entry viewed as (B, V, C, h, w).
  std::vector<torch::Tensor> forward5d(const torch::Tensor& x);

 private:
  FeatureOptions options_;
  torch::nn::Conv2d conv_stem{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr};
  // Python Sequential(*blocks[a:b]) of timm stages (Sequentials): lists of lists keep the indices.
  torch::nn::ModuleList block0{nullptr}, block1{nullptr}, block2{nullptr}, block3{nullptr}, block4{nullptr};
  Conv2xIN deconv32_16{nullptr}, deconv16_8{nullptr}, deconv8_4{nullptr};
  BasicConvIN conv4{nullptr};
};
TORCH_MODULE(Feature);

}  // namespace igev::core
