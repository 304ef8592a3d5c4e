// Inference helpers that keep the CPU path on LibTorch 1.13's fast kernels (usable by both IGEV
// networks; nothing here is IGEV-Stereo-specific).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace igev::core {

// t's version counter (bumped by every in-place change), for caches of derived weights. Inference
// tensors (made under InferenceMode, e.g. a network loaded there) have none; they count as version
// 0, and the caches also key on the storage.
int64_t TensorVersion(const torch::Tensor& t);

// torch::cat(parts, 1) for (B, C_i, H, W) maps, written into one preallocated tensor in the memory
// format of parts[0]. LibTorch 1.13's cat along the channel axis of channels-last tensors takes a
// slow serial path (about 20x a plain copy here); this is a strided copy per part. Differentiable.
torch::Tensor CatChannels(const std::vector<torch::Tensor>& parts);

// A Conv2d followed by an eval-mode BatchNorm2d, computed as one convolution with the BatchNorm
// folded into its weights: w' = w·γ/√(σ²+ε), b' = (b − μ)·γ/√(σ²+ε) + β (in float64, then cast).
// The folded weights are cached and rebuilt when any of the parameters or statistics changes
// (version counter or storage), so loading a checkpoint later is safe. Inference only (the
// caller checks eval mode and no autograd). Equal to bn(conv(x)) up to float rounding.
class FoldedConvBatchNorm {
 public:
  torch::Tensor Forward(const torch::Tensor& x, const torch::nn::Conv2d& conv, const torch::nn::BatchNorm2d& bn);

 private:
  void Refresh(const torch::nn::Conv2d& conv, const torch::nn::BatchNorm2d& bn, const torch::Tensor& x);
  torch::Tensor weight_, bias_;
  std::vector<int64_t> key_;
};

}  // namespace igev::core
