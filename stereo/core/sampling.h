// Resampling helpers shared by IGEV-Stereo and IGEV-MVS (Python: core/update.py pool2x/interp,
// core/utils/utils.py bilinear_sampler, core/submodule.py context_upsample). Semantics in
// ../shared/docs/igev_reference.md §1.
#pragma once

#include <torch/torch.h>

namespace igev::core {

// pool2x: avg_pool2d(kernel 3, stride 2, padding 1, count_include_pad=True). (B,C,H,W) -> (B,C,⌈H/2⌉,⌈W/2⌉).
torch::Tensor Pool2x(const torch::Tensor& x);

// interp(x, dest): bilinear resize of x to dest's H×W with align_corners=True. The Stereo version
// computes in float32 and casts back to x's dtype (a no-op for float32 inputs).
torch::Tensor Interp(const torch::Tensor& x, const torch::Tensor& dest);

// bilinear_sampler for the 1-D volume lookups: img (N, C, 1, L), coords (N, 1, K, 2) holding
// (x, y ≡ 0) in index units. Returns (N, C, 1, K): exact linear interpolation at x, with samples
// outside [0, L-1] reading 0 (grid_sample, zeros padding, align_corners=True).
torch::Tensor BilinearSampler1D(const torch::Tensor& img, const torch::Tensor& coords);

// Linear 1-D lookup without the grid_sample detour: volume (N, L), positions (N, K) in index units.
// out[n,k] = linear interpolation of volume[n] at positions[n,k], neighbours outside [0, L-1] read 0
// (so it equals BilinearSampler1D). Differentiable with respect to `volume` (not `positions`).
torch::Tensor LinearLookup1D(const torch::Tensor& volume, const torch::Tensor& positions);

// context_upsample(d_low (B,1,h,w), W (B,9,4h,4w)): Σ_k W_k · (3×3 zero-padded neighbourhood k of
// d_low, nearest-upsampled ×4), k = 3·ky + kx over offsets (ky−1, kx−1). Returns (B, 4h, 4w).
torch::Tensor ContextUpsample(const torch::Tensor& disp_low, const torch::Tensor& up_weights);

}  // namespace igev::core
