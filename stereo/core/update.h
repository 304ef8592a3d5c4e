// The recurrent update block shared by IGEV-Stereo and IGEV-MVS (Python: core/update.py:
// ConvGRU, BasicMotionEncoder, DispHead, BasicMultiUpdateBlock). MVS runs it without context
// (no cz/cr/cq), Stereo with the per-level context terms from context_zqr_convs.
// Tensor layouts (B, C, H, W) float32; net[0] at 1/4 resolution, net[1] at 1/8, net[2] at 1/16.
#pragma once

#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <vector>

#include "stereo/core/winograd_conv.h"

namespace igev::core {

// The context terms of one ConvGRU (Stereo): cz, cr, cq, each (B, hidden, H, W), added before the
// sigmoid / sigmoid / tanh. Empty tensors mean "no context" (MVS).
struct GruContext {
  torch::Tensor cz, cr, cq;
  bool defined() const { return cz.defined(); }
};

// ConvGRU(hidden, input, k=3): convz/convr/convq Conv2d((hidden+input) → hidden, k, padding k/2, bias).
// h' = (1−z)·h + z·q with z = σ(convz([h,x]) + cz), r = σ(convr([h,x]) + cr),
// q = tanh(convq([r·h, x]) + cq), x = cat(x_list).
class ConvGRUImpl : public torch::nn::Module {
 public:
  ConvGRUImpl(int64_t hidden_dim, int64_t input_dim, int64_t kernel_size = 3);
  torch::Tensor forward(const torch::Tensor& h, const GruContext& context, const std::vector<torch::Tensor>& x_list);

  // Inference fast path (autograd off). Splitting every gate's weights into the part that reads h
  // and the part that reads x turns the five convolutions over concatenated inputs into three
  // (x → z|r|q, h → z|r, r·h → q) and avoids the concatenations of [h, x] and [r·h, x]. Mathematically
  // identical to forward(); rounding differs at the 1e-7 relative level (about 2e-6 with
  // `winograd`, which runs the three convolutions on oneDNN's Winograd kernel when it applies). The
  // fused weights are cached and rebuilt when a parameter changes version (e.g. after loading a
  // checkpoint).
  torch::Tensor ForwardFused(const torch::Tensor& h, const GruContext& context, const std::vector<torch::Tensor>& x_list,
                             bool winograd = false);

  torch::nn::Conv2d convz{nullptr}, convr{nullptr}, convq{nullptr};

 private:
  void RefreshFusedWeights();
  int64_t hidden_dim_;
  int64_t padding_;
  torch::Tensor w_x_, b_x_, w_hzr_, w_hq_;  // fused weights (see ForwardFused)
  std::vector<int64_t> weight_versions_;
  WinogradConv3x3 wino_x_, wino_hzr_, wino_hq_;
};
TORCH_MODULE(ConvGRU);

// BasicMotionEncoder(cor_planes): convc1 1×1 (cor_planes→64) + ReLU, convc2 3×3 64→64 + ReLU;
// convd1 7×7 (1→64) + ReLU, convd2 3×3 + ReLU; conv 3×3 128→127 + ReLU on cat([cor, disp]).
// forward(disp (B,1,H,W), corr (B,cor_planes,H,W)) → (B,128,H,W) = cat([features (127), disp]).
// cor_planes is 36 for IGEV-MVS, 162 for IGEV-Stereo.
class BasicMotionEncoderImpl : public torch::nn::Module {
 public:
  explicit BasicMotionEncoderImpl(int64_t cor_planes);
  torch::Tensor forward(const torch::Tensor& disp, const torch::Tensor& corr);

  // Inference (autograd off): the 127 feature channels of forward(), before disp is appended,
  // with in-place ReLUs and, with `winograd`, the 3×3 convolutions on oneDNN's Winograd kernel.
  torch::Tensor ForwardFeatures(const torch::Tensor& disp, const torch::Tensor& corr, bool winograd);

  torch::nn::Conv2d convc1{nullptr}, convc2{nullptr}, convd1{nullptr}, convd2{nullptr}, conv{nullptr};

 private:
  WinogradConv3x3 wino_c2_, wino_d2_, wino_conv_;
};
TORCH_MODULE(BasicMotionEncoder);

// DispHead(input 128, hidden 256, output 1): conv2(relu(conv1(x))), both 3×3 with bias.
class DispHeadImpl : public torch::nn::Module {
 public:
  DispHeadImpl(int64_t input_dim = 128, int64_t hidden_dim = 256, int64_t output_dim = 1);
  torch::Tensor forward(const torch::Tensor& x);
  // forward() with conv1 on oneDNN's Winograd kernel where it applies (inference only).
  torch::Tensor ForwardWinograd(const torch::Tensor& x);

  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};

 private:
  WinogradConv3x3 wino_conv1_;
};
TORCH_MODULE(DispHead);

struct UpdateBlockOptions {
  // Channels of the lookup (BasicMotionEncoder cor_planes): 36 for MVS, 162 for Stereo.
  int64_t cor_planes = 36;
  // hidden_dims of the Python code ([128]*3 in both networks): [0] is the 1/16 GRU, [2] the 1/4 one.
  std::array<int64_t, 3> hidden_dims = {128, 128, 128};
  // n_gru_layers (3 in both networks): which coarser levels exist and feed the finer ones.
  int n_gru_layers = 3;
  // Use ConvGRU::ForwardFused when autograd is off (same result to rounding, faster).
  bool fused_gru = true;
  // On the inference path, run the 3×3 convolutions on oneDNN's Winograd kernel where it applies
  // (core::WinogradConv3x3: float32 CPU, no autocast; about 2e-6 relative rounding difference).
  bool winograd = true;
};

// What BasicMultiUpdateBlock returns: the updated hidden states, the 1/4-res mask features of
// mask_feat_4 (B,32,h,w) and the disparity/index update (B,1,h,w).
struct UpdateBlockOutput {
  std::vector<torch::Tensor> net;
  torch::Tensor mask_feat_4;
  torch::Tensor delta_disp;
};

// BasicMultiUpdateBlock: gru16 → gru08 → gru04 (each using the already updated coarser state),
// then disp_head and mask_feat_4 on net[0]. Submodules encoder, gru04, gru08, gru16, disp_head,
// mask_feat_4 (Sequential: 0 = Conv2d 128→32 3×3, 1 = ReLU).
class BasicMultiUpdateBlockImpl : public torch::nn::Module {
 public:
  explicit BasicMultiUpdateBlockImpl(const UpdateBlockOptions& options = UpdateBlockOptions());

  // net: hidden states [1/4, 1/8, 1/16] (n_gru_layers of them); context: per level the GRU context
  // (empty vector = none, MVS); corr (B,cor_planes,h,w); disp (B,1,h,w). `net` is taken by value and
  // returned updated in the output. With update=false only the hidden states are computed.
  UpdateBlockOutput forward(std::vector<torch::Tensor> net, const std::vector<GruContext>& context,
                            const torch::Tensor& corr, const torch::Tensor& disp, bool iter04 = true,
                            bool iter08 = true, bool iter16 = true, bool update = true);

  // The inference path used by both networks when autograd is off: forward(update=false) with every
  // GRU level updated, the fused gates, each GRU input concatenated once, and Winograd convolutions
  // (options.winograd). Falls back to forward() when in-place ops are not allowed or fused_gru is
  // off. motion_out, if given, receives the motion encoder's output (B,128,h,w), for traces.
  std::vector<torch::Tensor> UpdateHidden(std::vector<torch::Tensor> net, const std::vector<GruContext>& context,
                                          const torch::Tensor& corr, const torch::Tensor& disp,
                                          torch::Tensor* motion_out = nullptr);
  // The heads on the updated net[0]: the disparity/index update (disp_head) and the mask features
  // (mask_feat_4), on the same inference path as UpdateHidden. Test-mode callers compute the mask
  // features only in iterations whose prediction they upsample.
  torch::Tensor DeltaDisp(const torch::Tensor& net04);
  torch::Tensor MaskFeatures(const torch::Tensor& net04);

  BasicMotionEncoder encoder{nullptr};
  ConvGRU gru04{nullptr}, gru08{nullptr}, gru16{nullptr};
  DispHead disp_head{nullptr};
  torch::nn::Sequential mask_feat_4{nullptr};

 private:
  torch::Tensor Gru(ConvGRU& gru, const torch::Tensor& h, const GruContext& c, const std::vector<torch::Tensor>& x);
  bool FastPath() const;
  UpdateBlockOptions options_;
  WinogradConv3x3 wino_mask_;
};
TORCH_MODULE(BasicMultiUpdateBlock);

}  // namespace igev::core
