// Building blocks shared by IGEV-Stereo and IGEV-MVS, ported one class per Python class from the
// authors' core/submodule.py (gangweiX/IGEV, IGEV-Stereo/core/submodule.py and
// IGEV-MVS/core/submodule.py, which agree on everything here). See
// ../shared/docs/igev_reference.md §1 for the semantics; registered submodule names are the Python
// attribute names so that state_dict keys match the checkpoints exactly.
//
// Tensor layouts are PyTorch's: 2-D maps (B, C, H, W), 3-D volumes (B, C, D, H, W), float32 (or the
// dtype of the weights). Every module also accepts channels-last inputs.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace igev::core {

// True when ops may overwrite their inputs: autograd is off (NoGradGuard / InferenceMode). Training
// keeps the out-of-place ops of the Python code.
bool InPlaceAllowed();

// LeakyReLU with PyTorch's default negative slope 0.01 (nn.LeakyReLU() created inside forward).
// The trailing underscore: when InPlaceAllowed() it overwrites x, so pass a temporary.
torch::Tensor LeakyRelu_(torch::Tensor x);

// Constructor arguments of BasicConv / BasicConv_IN. Kernel, stride, padding and dilation apply to
// every spatial axis (the only form IGEV uses).
struct BasicConvOptions {
  BasicConvOptions(int64_t in_channels, int64_t out_channels) : in_channels(in_channels), out_channels(out_channels) {}
  int64_t in_channels;
  int64_t out_channels;
  bool deconv = false;   // ConvTranspose instead of Conv.
  bool is_3d = false;    // 3-D (B,C,D,H,W) instead of 2-D.
  bool norm = true;      // Apply the norm (bn / IN). The BN module is built either way (it is in the state_dict).
  bool relu = true;      // Apply LeakyReLU(0.01) at the end.
  int64_t kernel_size = 3;
  int64_t stride = 1;
  int64_t padding = 1;
  int64_t dilation = 1;
};

// Builder helper: BasicConvOptions with the common fields set, as the Python kwargs do.
BasicConvOptions ConvOpts(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding,
                          bool is_3d = false, bool deconv = false);

// BasicConv: conv (bias=False) [+ BatchNorm] [+ LeakyReLU 0.01]. Submodules "conv", "bn".
class BasicConvImpl : public torch::nn::Module {
 public:
  explicit BasicConvImpl(const BasicConvOptions& options);
  torch::Tensor forward(torch::Tensor x);
  const BasicConvOptions& options() const { return options_; }

 private:
  BasicConvOptions options_;
  torch::nn::Conv2d conv2d_{nullptr};
  torch::nn::Conv3d conv3d_{nullptr};
  torch::nn::ConvTranspose2d deconv2d_{nullptr};
  torch::nn::ConvTranspose3d deconv3d_{nullptr};
  torch::nn::BatchNorm2d bn2d_{nullptr};
  torch::nn::BatchNorm3d bn3d_{nullptr};
};
TORCH_MODULE(BasicConv);

// BasicConv_IN: conv (bias=False) [+ InstanceNorm (affine=False, no running stats)] [+ LeakyReLU].
// Submodules "conv", "IN" (the norm has no parameters, so only conv.weight is in the state_dict).
class BasicConvINImpl : public torch::nn::Module {
 public:
  explicit BasicConvINImpl(const BasicConvOptions& options);
  torch::Tensor forward(torch::Tensor x);

 private:
  BasicConvOptions options_;
  torch::nn::Conv2d conv2d_{nullptr};
  torch::nn::Conv3d conv3d_{nullptr};
  torch::nn::ConvTranspose2d deconv2d_{nullptr};
  torch::nn::ConvTranspose3d deconv3d_{nullptr};
};
TORCH_MODULE(BasicConvIN);

// Instance norm over every (sample, channel) with eps 1e-5 and no affine terms (nn.InstanceNorm2d/3d
// defaults), computed in the input's memory format (LibTorch's instance_norm copies channels-last
// inputs to NCHW). Overwrites x when InPlaceAllowed(), so pass a temporary.
torch::Tensor InstanceNorm_(torch::Tensor x, double eps = 1e-5);

// nn.InstanceNorm2d/3d(C) with the defaults (affine=False, track_running_stats=False), as a
// parameter-free module for Sequentials (stem_2.2, spx_4.2, ...). Uses InstanceNorm_.
class InstanceNormImpl : public torch::nn::Module {
 public:
  InstanceNormImpl() = default;
  torch::Tensor forward(torch::Tensor x) { return InstanceNorm_(std::move(x)); }
};
TORCH_MODULE(InstanceNorm);

// Conv2x / Conv2x_IN with the arguments IGEV uses: concat=True, keep_concat=True, and a
// stride-2 conv1 (k=4 p=1 when deconv, else k=3 p=1). forward(x, rem): conv1(x), resized to rem's
// H×W (nearest) if the shapes differ, cat([x, rem]) (x first), conv2 → 2·out channels.
struct Conv2xOptions {
  Conv2xOptions(int64_t in_channels, int64_t out_channels) : in_channels(in_channels), out_channels(out_channels) {}
  int64_t in_channels;
  int64_t out_channels;
  bool deconv = true;
  bool is_3d = false;
  bool norm = true;  // norm of conv2 (conv1 always has it), like Python's `bn` / `IN` argument.
  bool relu = true;  // relu of conv2.
};

class Conv2xImpl : public torch::nn::Module {
 public:
  explicit Conv2xImpl(const Conv2xOptions& options);
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& rem);

 private:
  BasicConv conv1{nullptr};
  BasicConv conv2{nullptr};
};
TORCH_MODULE(Conv2x);

class Conv2xINImpl : public torch::nn::Module {
 public:
  explicit Conv2xINImpl(const Conv2xOptions& options);
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& rem);

 private:
  BasicConvIN conv1{nullptr};
  BasicConvIN conv2{nullptr};
};
TORCH_MODULE(Conv2xIN);

// Shared tail of Conv2x/Conv2x_IN: nearest resize of x to rem's H×W when the shapes differ, then
// cat([x, rem], 1).
torch::Tensor ResizeAndConcat(torch::Tensor x, const torch::Tensor& rem);

// FeatureAtt(cv_chan, feat_chan): cv (B,cv_chan,D,h,w) * sigmoid(att(feat)) broadcast over D, with
// att = Conv2d 1×1 (bias) ∘ BasicConv 1×1 (feat_chan → feat_chan/2, BN, LeakyReLU). Submodule
// "feat_att" (a Sequential with indices 0, 1).
class FeatureAttImpl : public torch::nn::Module {
 public:
  FeatureAttImpl(int64_t cv_chan, int64_t feat_chan);
  torch::Tensor forward(const torch::Tensor& cv, const torch::Tensor& feat);

 private:
  torch::nn::Sequential feat_att{nullptr};
};
TORCH_MODULE(FeatureAtt);

// hourglass(in_channels): the 3-D U-Net that turns the cost volume into the geometry encoding
// volume. forward(x (B,C,D,h,w), features) with features = [f4, f8, f16, f32] whose channels are
// feat_channels = [*, 64, 192, 160] (only f8, f16, f32 are used). D, h, w must be multiples of 8.
// Output (B, out_channels, D, h, w): out_channels is 1 in IGEV-MVS, 8 in IGEV-Stereo.
// conv1_up has no BN and no activation, but its BN is registered (cost_agg.conv1_up.bn.*).
class HourglassImpl : public torch::nn::Module {
 public:
  HourglassImpl(int64_t in_channels, int64_t out_channels, std::vector<int64_t> feat_channels = {96, 64, 192, 160});
  torch::Tensor forward(const torch::Tensor& x, const std::vector<torch::Tensor>& features);

 private:
  torch::nn::Sequential conv1{nullptr}, conv2{nullptr}, conv3{nullptr};
  BasicConv conv3_up{nullptr}, conv2_up{nullptr}, conv1_up{nullptr};
  torch::nn::Sequential agg_0{nullptr}, agg_1{nullptr};
  FeatureAtt feature_att_8{nullptr}, feature_att_16{nullptr}, feature_att_32{nullptr};
  FeatureAtt feature_att_up_16{nullptr}, feature_att_up_8{nullptr};
};
TORCH_MODULE(Hourglass);

}  // namespace igev::core
