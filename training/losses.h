// The authors' training losses (../shared/docs/igev_reference.md section 9), on (B,1,H,W) tensors.
#pragma once

#include <torch/torch.h>

#include <vector>

namespace igev::training {

// gamma' = gamma^(15 / (N - 1)) and the weight of prediction i of N: gamma'^(N - 1 - i). The authors'
// code divides by zero for N = 1; here N = 1 gives weight 1.
double SequenceWeight(double gamma, int num_predictions, int i);

// IGEV-MVS train_mvs.py sequence_loss: with m = mask > 0.5 (pooled over the batch) and
// v_gt = DepthToIndex(depth_gt) = (1/(d + 1e-5) - 1/d_max) / (1/d_min - 1/d_max),
//   L = mean_m |init - v_gt| + sum_i w_i mean_m |pred_i - v_gt|   (plain L1, not smooth L1).
// depth_min / depth_max are (B,). Returns a 0-d float32 tensor (0 if no pixel is valid).
torch::Tensor MvsSequenceLoss(const torch::Tensor& init_index, const std::vector<torch::Tensor>& indices,
                              const torch::Tensor& depth_gt, const torch::Tensor& mask, const torch::Tensor& depth_min,
                              const torch::Tensor& depth_max, double gamma = 0.9);

// IGEV-Stereo train_stereo.py sequence_loss: valid = (valid >= 0.5) & (|gt| < max_disp), pooled,
//   L = SmoothL1_beta1(init, gt) + sum_i w_i mean_valid |pred_i - gt|, in full-resolution pixels.
// disp_gt (B,1,H,W), valid (B,H,W) or (B,1,H,W).
torch::Tensor StereoSequenceLoss(const torch::Tensor& init_disparity, const std::vector<torch::Tensor>& disparities,
                                 const torch::Tensor& disp_gt, const torch::Tensor& valid, double gamma = 0.9,
                                 double max_disp = 192);

}  // namespace igev::training
