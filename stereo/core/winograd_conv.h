// 3x3, stride-1, padding-1 2-D convolutions through oneDNN's Winograd F(4x4, 3x3) kernel, for the
// inference path of the update block, which is ~80% of both networks' CPU time.
//
// Why by hand: LibTorch 1.13 always asks oneDNN for direct convolution
// (algorithm::convolution_direct) and offers no switch. oneDNN itself (the same libdnnl.so.2 that
// Debian's LibTorch links) has a Winograd kernel for AVX-512 that does the GRU's 3x3 convolutions
// in about 2.25x fewer multiplications. This class calls it on the tensors' memory and keeps the
// transformed weights. Winograd rounds differently from direct convolution: about 2e-6 of the
// output's magnitude, far inside the 1e-4 parity tolerance.
//
// Optional. The build defines IGEV_HAVE_ONEDNN when oneDNN's headers are found (Debian:
// libdnnl-dev). Without it, or on CUDA tensors, under autograd or autocast, or for shapes the kernel
// does not take, operator() is plain torch::conv2d. That keeps the network code building against
// any LibTorch, CUDA ones included.
#pragma once

#include <torch/torch.h>

#include <memory>

namespace igev::core {

// True when this build has oneDNN and the CPU runs its Winograd kernel (tried once on a small
// problem; AVX-512 is needed).
bool WinogradAvailable();

// One convolution site, for example a GRU gate. It caches the oneDNN primitive and the weights in
// Winograd form, and rebuilds them when the input shape or a weight tensor changes (version counter
// or storage), so loading a checkpoint later is safe. Not thread-safe; neither are the modules.
class WinogradConv3x3 {
 public:
  WinogradConv3x3();
  ~WinogradConv3x3();
  WinogradConv3x3(WinogradConv3x3&&) noexcept;
  WinogradConv3x3& operator=(WinogradConv3x3&&) noexcept;

  // conv2d(x, weight, bias, stride 1, padding 1) for x (B, C, H, W) and weight (O, C, 3, 3); bias
  // may be undefined. With `enabled` false, or when the fast path does not apply, this is
  // torch::conv2d. The result is channels-last on the fast path.
  torch::Tensor Forward(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                        bool enabled = true);

  // True when the last Forward() ran on oneDNN's Winograd kernel (for tests and benchmarks).
  bool last_used_winograd() const { return last_used_winograd_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool last_used_winograd_ = false;
};

}  // namespace igev::core
