// IGEV-MVS in LibTorch: a port of the authors' IGEV-MVS/core/igev_mvs.py (gangweiX/IGEV, class
// IGEVMVS), number for number in float32. See ../shared/docs/igev_reference.md §1–§3 and §10.
//
// Inputs of forward() (all on the module's device):
//   images     (B, V, 3, H, W) float32, RGB normalised to [-1, 1] as 2·(rgb/255) − 1. View 0 is the
//              reference, views 1..V−1 the sources (V ≥ 2). Any H, W ≥ 32: inputs that are not
//              multiples of 32 are padded at the bottom and right (edge replicate) to the next
//              multiple of 32 and every output is cropped back to H × W. Padding at the bottom/right
//              keeps pixel coordinates, so the projections stay valid unchanged.
//   proj       (B, V, 4, 4) float32 or float64: per view the 1/4-resolution projection
//              [K/4 · [R|t]; 0 0 0 1] (the loaders' proj_matrices['level_2']): K is the intrinsic
//              matrix of the H × W input with rows 0–1 multiplied by 1/4 (no half-pixel shift),
//              [R|t] the world→camera transform. Only ref⁻¹ composed with each source is used,
//              inverted in float64.
//   depth_min, depth_max  (B,) float32/float64, 0 < depth_min < depth_max, per sample, in the
//              units of t. The D depth hypotheses are evenly spaced in inverse depth between them.
// Outputs (IGEVMVSOutput), all (B, 1, H, W) float32 at the input size:
//   init_index   the initial estimate (soft-argmin of the regularised volume), convex-upsampled
//                with the spx weights, divided by D − 1.
//   indices      per GRU iteration the upsampled estimate / (D − 1); in test mode (the default for
//                inference) only the last one, as in the Python test_mode, unless
//                keep_all_iterations is set.
//   index        the final normalised inverse-depth index (= indices.back()): 0 = depth_max,
//                1 = depth_min; not clamped (it can leave [0, 1] slightly).
//   depth        metric depth of `index`: 1 / (1/depth_max + index·(1/depth_min − 1/depth_max)),
//                computed in float64 (evaluate_mvs.py depth_unnormalization).
//   confidence   in [0, 1]: the probability mass of the regularised volume (softmax over the D
//                bins at 1/4 resolution) inside ±confidence_radius bins of the final 1/4-resolution
//                estimate, bilinearly upsampled (align_corners=False). The authors' code has none;
//                this is for filtering and fusion.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "stereo/core/extractor.h"
#include "stereo/core/forward_util.h"
#include "stereo/core/inference_options.h"
#include "stereo/core/submodule.h"
#include "stereo/core/update.h"
#include "mvs/mvs_modules.h"

namespace igev::mvs {

// How the per-view correlation volumes are computed.
enum class CostVolumeMode {
  kAuto,       // kFused on CPU when autograd is off, else kReference.
  kReference,  // grid_sample warping + channel mean (the Python code); differentiable.
  kFused,      // a CPU kernel that never materialises the warped C×D×h×w volume; inference only.
};

// The inference settings shared with IGEV-Stereo (iterations, the CPU fast paths, bf16, adaptive
// iterations) come from core::InferenceOptions. Here: iterations as evaluate_mvs.py --iteration 32
// (train_mvs.py 22); bf16 runs the hidden-state convolutions and the GRU update block (~80% of the
// time) under autocast, while the features (measured slower in bf16), the correlation volume, the
// 3-D hourglass (whose oneDNN bf16 convolutions are not faster here), softmax/soft-argmin, the
// lookups, the index accumulation and the upsampling stay float32; channels_last leaves the 3-D
// volumes NCDHW (faster for LibTorch 1.13's 3-D convolutions); adaptive_threshold is in depth
// samples (index units 0..D−1) of the 1/4-resolution estimate.
struct IGEVMVSOptions : core::InferenceOptions {
  // Depth hypotheses D (IGEVMVS.num_sample = 64, hard-coded in the Python code). Must be a multiple
  // of 8 (the 3-D hourglass halves D three times); the checkpoints assume 64.
  int num_samples = 64;
  // Activation after the backbone stem: relu6 (timm >= 0.6, the released checkpoint, default) or
  // none (timm 0.5.4). See ../shared/fixtures/README.md.
  core::StemActivation stem_activation = core::StemActivation::kReLU6;
  // Correlation implementation (see CostVolumeMode).
  CostVolumeMode cost_volume = CostVolumeMode::kAuto;
  // kReference only: warp this many depth planes per grid_sample call (0 = all D at once). Without
  // autograd only one chunk of the warped volume is alive at a time (C·chunk·h·w floats).
  int depth_chunk = 0;
  // Half-width, in depth bins, of the window whose probability mass is the confidence.
  int confidence_radius = 2;

  // Throws igev::Error naming the bad field.
  void Check() const;
};

// Everything forward() returns; see the header comment for layouts and ranges.
struct IGEVMVSOutput {
  torch::Tensor init_index;
  std::vector<torch::Tensor> indices;
  torch::Tensor index;
  torch::Tensor depth;
  torch::Tensor confidence;
  // The final estimate at 1/4 resolution in index units 0..D−1, (B, 1, h, w) of the padded input.
  torch::Tensor index_quarter;
  // GRU iterations actually run (< options.iterations only with adaptive_threshold > 0), and the
  // mean |update| of the 1/4-resolution estimate in the last one, in depth samples.
  int iterations_run = 0;
  double last_mean_update = 0;
};

// Seconds spent in the stages of the last forward() (filled when set_timing(true); on CUDA each stage
// synchronises the device first). timings() gives wall-clock time,
// cpu_timings() the process CPU time (all threads), which stays meaningful on a loaded machine.
struct IGEVMVSTimings {
  double features = 0;        // backbone, stems, matching descriptors, spx weights of the initial estimate
  double cost_volume = 0;     // per-view warping/correlation, view weights, weighted average
  double regularisation = 0;  // corr_stem, attention, hourglass, hidden states, initial estimate, lookup pyramids
  std::vector<double> iterations;  // per GRU iteration: volume lookup + update block (+ its upsampling if kept)
  double upsampling = 0;      // the final convex upsampling(s), initial-estimate upsampling, depth, confidence
  double total = 0;
};

// Named intermediates for parity tests, keyed like the fixtures' forward hooks.
using IGEVMVSTrace = core::Trace;

class IGEVMVSImpl : public torch::nn::Module {
 public:
  explicit IGEVMVSImpl(const IGEVMVSOptions& options = IGEVMVSOptions());

  // test_mode: as the Python forward's test_mode (only the last iteration is upsampled). In
  // training mode (module.train()) use test_mode=false: BatchNorm uses batch statistics and
  // autograd flows through the iterations except through disp (detached at every iteration, as
  // in the authors' code). `trace`, if given, receives the intermediates the fixtures record (for
  // tests; costs memory).
  IGEVMVSOutput forward(const torch::Tensor& images, const torch::Tensor& proj, const torch::Tensor& depth_min,
                        const torch::Tensor& depth_max, bool test_mode = true, IGEVMVSTrace* trace = nullptr);

  const IGEVMVSOptions& options() const { return options_; }
  // Per-stage timing of forward() (off by default; adds no synchronisation on CPU).
  void set_timing(bool enabled) { timing_ = enabled; }
  const IGEVMVSTimings& timings() const { return timings_; }
  const IGEVMVSTimings& cpu_timings() const { return cpu_timings_; }
  // Changes the number of GRU iterations (e.g. 22 for training, 32 for evaluation).
  void set_iterations(int iterations);

  // Submodules in the Python registration order (state_dict order).
  core::BasicMultiUpdateBlock update_block{nullptr};
  torch::nn::Conv2d conv_hidden_1{nullptr}, conv_hidden_2{nullptr}, conv_hidden_4{nullptr};
  core::Feature feature{nullptr};
  torch::nn::Sequential stem_2{nullptr}, stem_4{nullptr};
  core::BasicConvIN conv{nullptr};
  torch::nn::Conv2d desc{nullptr};
  torch::nn::Sequential spx{nullptr};
  core::Conv2xIN spx_2{nullptr};
  torch::nn::Sequential spx_4{nullptr};
  PixelViewWeight pixel_view_weight{nullptr};
  core::BasicConv corr_stem{nullptr};
  core::FeatureAtt corr_feature_att{nullptr};
  core::Hourglass cost_agg{nullptr};
  core::Conv2x spx_2_gru{nullptr};
  torch::nn::Sequential spx_gru{nullptr};

 private:
  // The stages of forward() and their results (igev_mvs.cc).
  using ForwardContext = core::ForwardContext;
  struct ViewFeatures;
  struct GeometryEncoding;
  ViewFeatures ExtractFeatures(const torch::Tensor& imgs, int64_t batch, int64_t num_views, ForwardContext& ctx);
  torch::Tensor BuildCostVolume(ViewFeatures* features, const torch::Tensor& proj_all, const torch::Tensor& dmin,
                                const torch::Tensor& dmax, ForwardContext& ctx);
  GeometryEncoding EncodeGeometry(const torch::Tensor& init_corr_volume, const std::vector<torch::Tensor>& ref_feature,
                                  ForwardContext& ctx);
  IGEVMVSOutput RunUpdates(GeometryEncoding* geometry, const torch::Tensor& stem_2x, int64_t height, int64_t width,
                           bool test_mode, ForwardContext& ctx);
  torch::Tensor Confidence(const torch::Tensor& probability, const torch::Tensor& index_quarter, int64_t padded_h,
                           int64_t padded_w) const;
  torch::Tensor UpsampleDisp(const torch::Tensor& disp, const torch::Tensor& mask_feat_4, const torch::Tensor& stem_2x);
  IGEVMVSOptions options_;
  bool timing_ = false;
  IGEVMVSTimings timings_;
  IGEVMVSTimings cpu_timings_;
};
TORCH_MODULE(IGEVMVS);

// Converts normalised inverse-depth indices (B,1,H,W) to metric depth with per-sample ranges (B,):
// 1 / (1/depth_max + index·(1/depth_min − 1/depth_max)), in float64, returned as float32.
torch::Tensor IndexToDepth(const torch::Tensor& index, const torch::Tensor& depth_min, const torch::Tensor& depth_max);

// The inverse (the training loss's depth_normalization): (1/(depth + 1e-5) − 1/depth_max) /
// (1/depth_min − 1/depth_max), float32.
torch::Tensor DepthToIndex(const torch::Tensor& depth, const torch::Tensor& depth_min, const torch::Tensor& depth_max);

// Builds the level-2 projections the network takes from full-resolution intrinsics K (B,V,3,3) and
// world→camera extrinsics (B,V,4,4): [K_{1/4}·E[:3,:4]; 0 0 0 1] with K_{1/4} = K with rows 0–1 / 4.
torch::Tensor QuarterResolutionProjection(const torch::Tensor& intrinsics, const torch::Tensor& extrinsics);

}  // namespace igev::mvs
