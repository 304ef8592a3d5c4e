// IGEV-MVS-specific pieces (Python: IGEV-MVS/core/submodule.py DepthInitialization,
// PixelViewWeight, differentiable_warping; core/corr.py CorrBlock1D_Cost_Volume). Semantics in
// ../shared/docs/igev_reference.md §3, steps 7–13.
//
// Conventions: h×w is the 1/4-resolution grid of the network input; proj matrices are the level_2
// (1/4-resolution) 4×4 projections [K/4 · [R|t]; 0 0 0 1] mapping world points to pixel coordinates
// (x right, y down, integer pixel centres, no half-pixel offset). Depth samples are (B, D, h, w).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace igev::mvs {

// DepthInitialization: D depths per pixel, evenly spaced in inverse depth from depth_max (index 0)
// to depth_min (index D−1): depth_i = 1 / (inv_max + i/(D−1)·(inv_min − inv_max)).
// inv_depth_min / inv_depth_max are (B,1,1,1) float32. Returns (B, D, h, w) float32.
torch::Tensor DepthInitialization(const torch::Tensor& inv_depth_min, const torch::Tensor& inv_depth_max,
                                  int64_t num_samples, int64_t height, int64_t width);

// P = src_proj · ref_proj⁻¹ per sample, with the inverse taken in float64 (the Python code uses
// float32; double is more accurate for DTU-scale matrices). ref_proj, src_proj (B,4,4) of any
// floating dtype. Returns (B,4,4) float32. Throws if a matrix is singular or non-finite.
torch::Tensor RelativeProjection(const torch::Tensor& src_proj, const torch::Tensor& ref_proj);

// The sampling grid of differentiable_warping, normalised for grid_sample(align_corners=True):
// for every depth sample and ref pixel (x, y), X = R·[x, y, 1]·depth + t with [R|t] = P[:3]; points
// with Z ≤ 0.01 are moved to (w, h, 1) so they sample outside; then x/Z, y/Z are normalised by the
// source size. depth_samples (B, D, h, w); src_height/src_width the source feature size.
// Returns (B, D, h, w, 2) float32 (x first), computed without autograd.
torch::Tensor WarpingGrid(const torch::Tensor& proj, const torch::Tensor& depth_samples, int64_t src_height,
                          int64_t src_width);

// differentiable_warping(src_fea (B,C,h',w'), P, depth_samples (B,D,h,w)) → (B,C,D,h,w): bilinear
// grid_sample with zeros padding and align_corners=True. Differentiable with respect to src_fea.
// depth_chunk > 0 warps that many depth planes per grid_sample call (the result is the same).
torch::Tensor DifferentiableWarping(const torch::Tensor& src_fea, const torch::Tensor& proj,
                                    const torch::Tensor& depth_samples, int64_t depth_chunk = 0);

// Group correlation with G = 1 of one source view: mean over channels of warped(src)·ref, i.e.
// (B,1,D,h,w). Reference path: warps the whole (or depth-chunked) volume with grid_sample, keeps
// autograd. ref and src are (B,C,h,w).
torch::Tensor GroupCorrelationReference(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& proj,
                                        const torch::Tensor& depth_samples, int64_t depth_chunk = 0);

// The same correlation computed by a fused CPU kernel that samples the source features and takes the
// dot product with the reference on the fly, never materialising the (B,C,D,h,w) warped volume.
// Float32 CPU tensors only, no autograd (inference). Equal to the reference path up to rounding.
torch::Tensor GroupCorrelationFused(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& proj,
                                    const torch::Tensor& depth_samples);

// PixelViewWeight(G): x (B, G, D, h, w) → per-pixel view weight (B, 1, h, w) in [1/D, 1]:
// conv = [ConvReLU(G→16, 3×3, bias=False), Conv2d(16→1, 1×1, bias)] on every depth slice, softmax
// over D, max over D. Submodule "conv" (Sequential 0 = ConvReLU with its "conv", 1 = Conv2d).
class ConvReLUImpl : public torch::nn::Module {
 public:
  ConvReLUImpl(int64_t in, int64_t out);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
};
TORCH_MODULE(ConvReLU);

class PixelViewWeightImpl : public torch::nn::Module {
 public:
  explicit PixelViewWeightImpl(int64_t groups = 1);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Sequential conv{nullptr};
};
TORCH_MODULE(PixelViewWeight);

// CorrBlock1D_Cost_Volume(init_corr C0, corr Cg; radius r, 2 levels): per pixel 1-D pyramids over
// the depth axis (level 1 = average of pairs). Lookup(disp (B,1,h,w), index units 0..D−1) samples,
// at each level i ∈ {0, 1}, positions disp/2^i + k for k = −r..r with linear interpolation (zeros
// outside), in the order [Cg l0, C0 l0, Cg l1, C0 l1] → (B, 4·(2r+1), h, w) float32 (channels-last
// strides). Differentiable with respect to the volumes, not disp; without autograd on CPU a direct
// loop does the same arithmetic.
class CorrBlock1DCostVolume {
 public:
  // init_corr, corr: (B, 1, D, h, w). num_levels is fixed at 2 as in the Python code.
  CorrBlock1DCostVolume(const torch::Tensor& init_corr, const torch::Tensor& corr, int64_t radius = 4);
  torch::Tensor operator()(const torch::Tensor& disp) const;

 private:
  // The same lookup as a direct CPU loop (no autograd): flat_disp (B·h·w, 1) contiguous float32.
  torch::Tensor LookupCpu(const torch::Tensor& flat_disp) const;

  int64_t radius_;
  int64_t batch_, height_, width_;
  std::vector<torch::Tensor> corr_pyramid_;       // (B·h·w, D/2^i)
  std::vector<torch::Tensor> init_corr_pyramid_;  // (B·h·w, D/2^i)
  torch::Tensor offsets_;                         // (1, 2r+1): −r..r
};

}  // namespace igev::mvs
