#include "stereo/core/extractor.h"

#include "io/base/check.h"

namespace igev::core {
namespace nn = torch::nn;

StemActivation ParseStemActivation(const std::string& name) {
  if (name == "relu6") return StemActivation::kReLU6;
  if (name == "none") return StemActivation::kNone;
  THROW_CHECK(false) << "unknown stem activation '" << name << "' (expected relu6 or none)";
  return StemActivation::kReLU6;
}

std::string StemActivationName(StemActivation activation) {
  return activation == StemActivation::kReLU6 ? "relu6" : "none";
}

namespace {

torch::Tensor Relu6_(torch::Tensor x) {
  // LibTorch 1.13 has no bfloat16 CPU backward for hardtanh: under CPU autocast with autograd the
  // same function runs as clamp (equal forward; the gradient differs only at exactly 0 and 6).
  if (x.scalar_type() == torch::kBFloat16 && torch::GradMode::is_enabled()) return torch::clamp(x, 0.0, 6.0);
  return InPlaceAllowed() ? torch::hardtanh_(x, 0.0, 6.0) : torch::hardtanh(x, 0.0, 6.0);
}

nn::Conv2d PointwiseConv(int64_t in, int64_t out) { return nn::Conv2d(nn::Conv2dOptions(in, out, 1).bias(false)); }
nn::Conv2d DepthwiseConv(int64_t channels, int64_t stride) {
  return nn::Conv2d(nn::Conv2dOptions(channels, channels, 3).stride(stride).padding(1).groups(channels).bias(false));
}

// One timm stage (a Sequential in Python): a ModuleList keeps the indices, and unlike a nested
// torch::nn::Sequential it can hold our block types.
nn::ModuleList Stage(int64_t in, int64_t out, int64_t stride, int repeats) {
  nn::ModuleList stage;
  for (int i = 0; i < repeats; ++i) stage->push_back(InvertedResidual(i == 0 ? in : out, out, i == 0 ? stride : 1));
  return stage;
}

// Runs a Python `Sequential(*timm_stages)`: a list of stages, each a list of blocks.
torch::Tensor RunBlock(const nn::ModuleList& stages, torch::Tensor x) {
  for (const auto& stage : *stages) {
    for (const auto& block : *stage->as<nn::ModuleListImpl>()) {
      if (auto* ir = block->as<InvertedResidualImpl>()) {
        x = ir->forward(x);
      } else {
        x = block->as<DepthwiseSeparableConvImpl>()->forward(x);
      }
    }
  }
  return x;
}

}  // namespace

DepthwiseSeparableConvImpl::DepthwiseSeparableConvImpl(int64_t in, int64_t out, int64_t stride)
    : residual_(stride == 1 && in == out) {
  conv_dw = register_module("conv_dw", DepthwiseConv(in, stride));
  bn1 = register_module("bn1", nn::BatchNorm2d(in));
  conv_pw = register_module("conv_pw", PointwiseConv(in, out));
  bn2 = register_module("bn2", nn::BatchNorm2d(out));
}

torch::Tensor DepthwiseSeparableConvImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = Relu6_(bn1->forward(conv_dw->forward(x)));
  y = bn2->forward(conv_pw->forward(y));
  return residual_ ? y + x : y;
}

InvertedResidualImpl::InvertedResidualImpl(int64_t in, int64_t out, int64_t stride, int64_t expansion)
    : residual_(stride == 1 && in == out) {
  const int64_t mid = in * expansion;
  conv_pw = register_module("conv_pw", PointwiseConv(in, mid));
  bn1 = register_module("bn1", nn::BatchNorm2d(mid));
  conv_dw = register_module("conv_dw", DepthwiseConv(mid, stride));
  bn2 = register_module("bn2", nn::BatchNorm2d(mid));
  conv_pwl = register_module("conv_pwl", PointwiseConv(mid, out));
  bn3 = register_module("bn3", nn::BatchNorm2d(out));
}

torch::Tensor InvertedResidualImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = Relu6_(bn1->forward(conv_pw->forward(x)));
  y = Relu6_(bn2->forward(conv_dw->forward(y)));
  y = bn3->forward(conv_pwl->forward(y));
  if (!residual_) return y;
  return InPlaceAllowed() ? y.add_(x) : y + x;
}

FeatureImpl::FeatureImpl(const FeatureOptions& options) : options_(options) {
  conv_stem = register_module("conv_stem", nn::Conv2d(nn::Conv2dOptions(3, 32, 3).stride(2).padding(1).bias(false)));
  bn1 = register_module("bn1", nn::BatchNorm2d(32));
  // timm mobilenetv2_100 arch: ds_r1_k3_s1_c16, ir_r2_k3_s2_e6_c24, ir_r3_k3_s2_e6_c32,
  // ir_r4_k3_s2_e6_c64, ir_r3_k3_s1_e6_c96, ir_r3_k3_s2_e6_c160 (stage 6, c320, is not used).
  // IGEV slices blocks with layers = [1, 2, 3, 5, 6].
  nn::ModuleList stage0;
  stage0->push_back(DepthwiseSeparableConv(32, 16, 1));
  block0 = register_module("block0", nn::ModuleList());
  block1 = register_module("block1", nn::ModuleList());
  block2 = register_module("block2", nn::ModuleList());
  block3 = register_module("block3", nn::ModuleList());
  block4 = register_module("block4", nn::ModuleList());
  block0->push_back(stage0);
  block1->push_back(Stage(16, 24, 2, 2));
  block2->push_back(Stage(24, 32, 2, 3));
  block3->push_back(Stage(32, 64, 2, 4));
  block3->push_back(Stage(64, 96, 1, 3));
  block4->push_back(Stage(96, 160, 2, 3));

  const std::vector<int64_t> chans = {16, 24, 32, 96, 160};
  deconv32_16 = register_module("deconv32_16", Conv2xIN(Conv2xOptions(chans[4], chans[3])));
  deconv16_8 = register_module("deconv16_8", Conv2xIN(Conv2xOptions(chans[3] * 2, chans[2])));
  deconv8_4 = register_module("deconv8_4", Conv2xIN(Conv2xOptions(chans[2] * 2, chans[1])));
  conv4 = register_module("conv4", BasicConvIN(ConvOpts(chans[1] * 2, chans[1] * 2, 3, 1, 1)));
}

std::vector<torch::Tensor> FeatureImpl::forward(const torch::Tensor& input) {
  THROW_CHECK(input.dim() == 4 && input.size(1) == 3) << "Feature expects (N,3,H,W), got " << input.sizes();
  THROW_CHECK(input.size(2) % 32 == 0 && input.size(3) % 32 == 0)
      << "Feature needs H and W multiples of 32, got " << input.sizes();
  torch::Tensor x = bn1->forward(conv_stem->forward(input));
  if (options_.stem_activation == StemActivation::kReLU6) x = Relu6_(x);
  const torch::Tensor x2 = RunBlock(block0, x);
  const torch::Tensor x4 = RunBlock(block1, x2);
  const torch::Tensor x8 = RunBlock(block2, x4);
  const torch::Tensor x16 = RunBlock(block3, x8);
  const torch::Tensor x32 = RunBlock(block4, x16);

  const torch::Tensor y16 = deconv32_16->forward(x32, x16);
  const torch::Tensor y8 = deconv16_8->forward(y16, x8);
  torch::Tensor y4 = deconv8_4->forward(y8, x4);
  y4 = conv4->forward(y4);
  return {y4, y8, y16, x32};
}

std::vector<torch::Tensor> FeatureImpl::forward5d(const torch::Tensor& x) {
  THROW_CHECK(x.dim() == 5) << "Feature::forward5d expects (B,V,3,H,W), got " << x.sizes();
  const int64_t b = x.size(0), v = x.size(1);
  std::vector<torch::Tensor> out = forward(x.flatten(0, 1));
  for (torch::Tensor& t : out) t = t.unflatten(0, {b, v});
  return out;
}

}  // namespace igev::core
