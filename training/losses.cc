#include "training/losses.h"

#include <cmath>

#include "io/base/check.h"

namespace igev::training {
namespace {

// Mean of |a - b| (or SmoothL1) over the selected pixels; 0 (keeping the graph) when none is.
torch::Tensor MaskedMean(const torch::Tensor& err, const torch::Tensor& sel) {
  const torch::Tensor picked = err.masked_select(sel);
  if (picked.numel() == 0) return err.sum() * 0.0;
  return picked.mean();
}

}  // namespace

double SequenceWeight(double gamma, int num_predictions, int i) {
  if (num_predictions <= 1) return 1.0;
  const double adjusted = std::pow(gamma, 15.0 / (num_predictions - 1));
  return std::pow(adjusted, num_predictions - i - 1);
}

torch::Tensor MvsSequenceLoss(const torch::Tensor& init_index, const std::vector<torch::Tensor>& indices,
                              const torch::Tensor& depth_gt, const torch::Tensor& mask, const torch::Tensor& depth_min,
                              const torch::Tensor& depth_max, double gamma) {
  THROW_CHECK(!indices.empty()) << "MvsSequenceLoss needs at least one prediction";
  THROW_CHECK_EQ(depth_gt.dim(), 4) << "depth_gt must be (B,1,H,W)";
  const int64_t batch = depth_gt.size(0);
  const torch::Tensor sel = mask.reshape(depth_gt.sizes()) > 0.5;
  const torch::Tensor inv_min = (1.0 / depth_min.to(depth_gt.device(), torch::kFloat32)).reshape({batch, 1, 1, 1});
  const torch::Tensor inv_max = (1.0 / depth_max.to(depth_gt.device(), torch::kFloat32)).reshape({batch, 1, 1, 1});
  const torch::Tensor gt = ((1.0 / (depth_gt + 1e-5) - inv_max) / (inv_min - inv_max)).detach();
  torch::Tensor loss = MaskedMean((init_index.to(torch::kFloat32) - gt).abs(), sel);
  const int n = static_cast<int>(indices.size());
  for (int i = 0; i < n; ++i) {
    loss = loss + SequenceWeight(gamma, n, i) * MaskedMean((indices[i].to(torch::kFloat32) - gt).abs(), sel);
  }
  return loss;
}

torch::Tensor StereoSequenceLoss(const torch::Tensor& init_disparity, const std::vector<torch::Tensor>& disparities,
                                 const torch::Tensor& disp_gt, const torch::Tensor& valid, double gamma,
                                 double max_disp) {
  THROW_CHECK(!disparities.empty()) << "StereoSequenceLoss needs at least one prediction";
  THROW_CHECK_EQ(disp_gt.dim(), 4) << "disp_gt must be (B,1,H,W)";
  const torch::Tensor gt = disp_gt.to(torch::kFloat32).detach();
  // mag = sqrt(sum over the 1 channel of gt^2) = |gt|.
  const torch::Tensor sel = (valid.reshape(gt.sizes()) >= 0.5).logical_and(gt.abs() < max_disp);
  const torch::Tensor init_err = init_disparity.to(torch::kFloat32) - gt;
  const torch::Tensor abs_err = init_err.abs();
  // SmoothL1 with beta 1: 0.5 x^2 if |x| < 1 else |x| - 0.5.
  const torch::Tensor smooth = torch::where(abs_err < 1.0, 0.5 * init_err * init_err, abs_err - 0.5);
  torch::Tensor loss = MaskedMean(smooth, sel);
  const int n = static_cast<int>(disparities.size());
  for (int i = 0; i < n; ++i) {
    loss = loss + SequenceWeight(gamma, n, i) * MaskedMean((disparities[i].to(torch::kFloat32) - gt).abs(), sel);
  }
  return loss;
}

}  // namespace igev::training
