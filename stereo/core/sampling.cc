#include "stereo/core/sampling.h"

#include "io/base/check.h"

namespace igev::core {
namespace F = torch::nn::functional;

torch::Tensor Pool2x(const torch::Tensor& x) {
  return F::avg_pool2d(x, F::AvgPool2dFuncOptions(3).stride(2).padding(1).count_include_pad(true));
}

torch::Tensor Interp(const torch::Tensor& x, const torch::Tensor& dest) {
  const std::vector<int64_t> size = {dest.size(-2), dest.size(-1)};
  const auto options = F::InterpolateFuncOptions().size(size).mode(torch::kBilinear).align_corners(true);
  if (x.scalar_type() == torch::kFloat32) return F::interpolate(x, options);
  return F::interpolate(x.to(torch::kFloat32), options).to(x.scalar_type());
}

torch::Tensor BilinearSampler1D(const torch::Tensor& img, const torch::Tensor& coords) {
  THROW_CHECK(img.dim() == 4 && img.size(2) == 1) << "BilinearSampler1D expects (N,C,1,L), got " << img.sizes();
  THROW_CHECK(coords.dim() == 4 && coords.size(-1) == 2) << "coords must be (N,1,K,2), got " << coords.sizes();
  const int64_t width = img.size(-1);
  // Python: xgrid = 2*xgrid/(W-1) - 1, then grid_sample(align_corners=True).
  torch::Tensor xgrid = coords.narrow(-1, 0, 1);
  torch::Tensor ygrid = coords.narrow(-1, 1, 1);
  xgrid = 2 * xgrid / (width - 1) - 1;
  torch::Tensor grid = torch::cat({xgrid, ygrid}, -1);
  return torch::grid_sampler(img, grid, /*bilinear*/ 0, /*zeros*/ 0, /*align_corners=*/true);
}

torch::Tensor LinearLookup1D(const torch::Tensor& volume, const torch::Tensor& positions) {
  THROW_CHECK(volume.dim() == 2 && positions.dim() == 2 && volume.size(0) == positions.size(0))
      << "LinearLookup1D expects volume (N,L) and positions (N,K), got " << volume.sizes() << " and "
      << positions.sizes();
  const int64_t length = volume.size(1);
  const torch::Tensor p = positions.detach().to(volume.scalar_type());
  const torch::Tensor p0 = torch::floor(p);
  const torch::Tensor w1 = p - p0;
  const torch::Tensor w0 = 1 - w1;
  const torch::Tensor i0 = p0.to(torch::kLong);
  const torch::Tensor i1 = i0 + 1;
  const torch::Tensor m0 = ((i0 >= 0) & (i0 < length)).to(volume.scalar_type());
  const torch::Tensor m1 = ((i1 >= 0) & (i1 < length)).to(volume.scalar_type());
  const torch::Tensor v0 = volume.gather(1, i0.clamp(0, length - 1));
  const torch::Tensor v1 = volume.gather(1, i1.clamp(0, length - 1));
  return v0 * (w0 * m0) + v1 * (w1 * m1);
}

torch::Tensor ContextUpsample(const torch::Tensor& disp_low, const torch::Tensor& up_weights) {
  THROW_CHECK(disp_low.dim() == 4 && disp_low.size(1) == 1) << "context_upsample expects (B,1,h,w), got "
                                                            << disp_low.sizes();
  const int64_t b = disp_low.size(0), h = disp_low.size(2), w = disp_low.size(3);
  THROW_CHECK(up_weights.dim() == 4 && up_weights.size(0) == b && up_weights.size(1) == 9 &&
              up_weights.size(2) == 4 * h && up_weights.size(3) == 4 * w)
      << "context_upsample weights must be (B,9,4h,4w), got " << up_weights.sizes() << " for disp " << disp_low.sizes();
  torch::Tensor unfold = F::unfold(disp_low.contiguous(), F::UnfoldFuncOptions(3).dilation(1).padding(1)).reshape({b, 9, h, w});
  unfold = F::interpolate(unfold,
                          F::InterpolateFuncOptions().size(std::vector<int64_t>{4 * h, 4 * w}).mode(torch::kNearest));
  return (unfold * up_weights).sum(1);
}

}  // namespace igev::core
