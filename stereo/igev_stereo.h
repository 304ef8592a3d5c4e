// IGEV-Stereo in LibTorch: a port of the authors' IGEV-Stereo/core/igev_stereo.py (gangweiX/IGEV,
// class IGEVStereo), number for number in float32. See ../shared/docs/igev_reference.md §1, §2, §4,
// §7 and §10.
//
// Inputs of forward() (on the module's device; converted to float32):
//   left, right  (B, 3, H, W) RGB in 0..255, as the authors' demo and evaluation feed them (the
//                network normalises with 2·(x/255) − 1 itself). Any H, W ≥ 1: inputs that are not
//                multiples of 32 are replicate-padded as the authors' InputPadder does
//                (split [w//2, w−w//2, h//2, h−h//2]) and every output is cropped back to H × W,
//                which is exactly the demo path pad → model → unpad.
// Outputs (IGEVStereoOutput), full-resolution disparities (B, 1, H, W) float32 in pixels,
// positive, left pixel x matching right pixel x − d:
//   init_disparity  the soft-argmin of the geometry encoding volume, convex-upsampled ×4 (only
//                   computed when test_mode is false, as in the Python code).
//   disparities     one per GRU iteration when test_mode is false (the training output); in test
//                   mode only the last one, unless keep_all_iterations.
//   disparity       the final estimate (= disparities.back()).
//   disparity_quarter  the final estimate at 1/4 resolution of the padded input, in 1/4-res pixels.
#pragma once

#include <torch/torch.h>

#include <array>
#include <map>
#include <string>
#include <vector>

#include "stereo/core/extractor.h"
#include "stereo/core/forward_util.h"
#include "stereo/core/inference_options.h"
#include "stereo/core/submodule.h"
#include "stereo/core/update.h"
#include "stereo/stereo_modules.h"

namespace igev::stereo {

// How the volumes (gwc volume, combined geometry lookup) are computed.
enum class VolumeMode {
  kAuto,       // kFused on CPU when autograd is off, else kReference.
  kReference,  // tensor ops as the Python code; differentiable, any device.
  kFused,      // CPU kernels without per-disparity / per-tap temporaries; inference only.
};

// The inference settings shared with IGEV-MVS (iterations, the CPU fast paths, bf16, adaptive
// iterations) come from core::InferenceOptions. Here: iterations as demo_imgs.py /
// evaluate_stereo.py --valid_iters 32 (train_stereo.py --train_iters 22; save_disp.py 16); bf16 runs
// the context network and its zqr convolutions and the GRU update block under autocast, while the
// features (measured slower in bf16), the gwc and geometry volumes, the 3-D hourglass and classifier
// (oneDNN's bf16 3-D convolutions are not faster here), softmax/soft-argmin, the lookups, the
// disparity accumulation and the upsampling stay float32. Unlike mixed_precision (the authors' fp16
// autocast, not implemented), this is CPU bf16. adaptive_threshold is in full-resolution pixels
// (4 × the 1/4-resolution update).
struct IGEVStereoOptions : core::InferenceOptions {
  // --max_disp 192: the gwc volume has max_disp/4 disparities at 1/4 resolution. Must be a
  // multiple of 32 (the 3-D hourglass halves D three times); the checkpoints assume 192.
  int max_disp = 192;
  // --hidden_dims 128 128 128 (also the context dims).
  std::array<int64_t, 3> hidden_dims = {128, 128, 128};
  // --corr_levels 2, --corr_radius 4: levels and half-width of the combined-volume lookup.
  int corr_levels = 2;
  int corr_radius = 4;
  // --n_gru_layers 3 (1..3).
  int n_gru_layers = 3;
  // --mixed_precision: the authors' autocast. Only float32 is implemented on the CPU path
  // (evaluate/demo default precision_dtype 'float32'); setting this throws in Check().
  bool mixed_precision = false;
  // Volume implementations (see VolumeMode).
  VolumeMode volume_mode = VolumeMode::kAuto;
  // The 3-D volumes in channels-last-3d format too. LibTorch 1.13's oneDNN convolution has no
  // channels-last-3d path (it reorders to NCDHW), so the default keeps them contiguous.
  bool channels_last_3d = false;

  // Throws igev::Error naming the bad field.
  void Check() const;
};

struct IGEVStereoOutput {
  torch::Tensor init_disparity;
  std::vector<torch::Tensor> disparities;
  torch::Tensor disparity;
  torch::Tensor disparity_quarter;
  // GRU iterations actually run (< options.iterations only with adaptive_threshold > 0), and the
  // mean |update| of the disparity in the last one, in full-resolution pixels.
  int iterations_run = 0;
  double last_mean_update = 0;
};

// Named intermediates for parity tests, keyed like the fixtures' forward hooks; update-block entries
// for the first and the last iteration only.
using IGEVStereoTrace = core::Trace;

// Wall-clock seconds per stage of the last forward() (for the benchmark), summed over iterations.
struct IGEVStereoTimings {
  double features = 0;       // feature network, stems, matching descriptors (both images)
  double cost_volume = 0;    // gwc volume
  double aggregation = 0;    // corr_stem, feature attention, hourglass, classifier, init disparity
  double context = 0;        // context network, zqr convs, spx weights of the init disparity
  double geo_volume = 0;     // all-pairs correlation and pyramids
  double lookup = 0;         // combined-volume lookups (all iterations)
  double update = 0;         // update block (all iterations)
  double upsample = 0;       // convex upsampling of the predictions
  double total = 0;
};

class IGEVStereoImpl : public torch::nn::Module {
 public:
  explicit IGEVStereoImpl(const IGEVStereoOptions& options = IGEVStereoOptions());

  // test_mode as the Python forward's test_mode. In training (module.train(), test_mode=false)
  // BatchNorm uses batch statistics and autograd flows through the iterations except through the
  // disparity, which is detached at every iteration as in the authors' code. `trace`, if given,
  // receives the intermediates the fixtures record (costs memory).
  IGEVStereoOutput forward(const torch::Tensor& left, const torch::Tensor& right, bool test_mode = true,
                           IGEVStereoTrace* trace = nullptr);

  const IGEVStereoOptions& options() const { return options_; }
  void set_iterations(int iterations);
  // Wall-clock times of the last forward() (filled only when timing is enabled; CUDA work is
  // synchronised per stage then), and the process CPU times of the same stages (all threads).
  const IGEVStereoTimings& timings() const { return timings_; }
  const IGEVStereoTimings& cpu_timings() const { return cpu_timings_; }
  void set_timing(bool enabled) { timing_ = enabled; }

  // Submodules in the Python registration order (state_dict order).
  MultiBasicEncoder cnet{nullptr};
  core::BasicMultiUpdateBlock update_block{nullptr};
  torch::nn::ModuleList context_zqr_convs{nullptr};
  core::Feature feature{nullptr};
  torch::nn::Sequential stem_2{nullptr}, stem_4{nullptr};
  torch::nn::Sequential spx{nullptr};
  core::Conv2xIN spx_2{nullptr};
  torch::nn::Sequential spx_4{nullptr};
  core::Conv2x spx_2_gru{nullptr};
  torch::nn::Sequential spx_gru{nullptr};
  core::BasicConvIN conv{nullptr};
  torch::nn::Conv2d desc{nullptr};
  core::BasicConv corr_stem{nullptr};
  core::FeatureAtt corr_feature_att{nullptr};
  core::Hourglass cost_agg{nullptr};
  torch::nn::Conv3d classifier{nullptr};

 private:
  // The stages of forward() and their results (igev_stereo.cc).
  struct ForwardContext;
  struct PairFeatures;
  struct GruContext;
  PairFeatures ExtractFeatures(const torch::Tensor& image1, const torch::Tensor& image2, ForwardContext& ctx);
  torch::Tensor EncodeGeometry(torch::Tensor gwc_volume, const std::vector<torch::Tensor>& features_left,
                               torch::Tensor* init_disp, ForwardContext& ctx);
  torch::Tensor InitialUpsamplingWeights(const torch::Tensor& feature_4x, const torch::Tensor& stem_2x,
                                         ForwardContext& ctx);
  GruContext ContextNetwork(const torch::Tensor& image1, ForwardContext& ctx);
  IGEVStereoOutput RunUpdates(const CombinedGeoEncodingVolume& geo_fn, bool fused, GruContext gru,
                              const torch::Tensor& init_disp, const torch::Tensor& stem_2x, const InputPadder& padder,
                              bool test_mode, ForwardContext& ctx);
  torch::Tensor UpsampleDisp(const torch::Tensor& disp, const torch::Tensor& mask_feat_4, const torch::Tensor& stem_2x);
  IGEVStereoOptions options_;
  IGEVStereoTimings timings_;
  IGEVStereoTimings cpu_timings_;
  bool timing_ = false;
};
TORCH_MODULE(IGEVStereo);

// The module's parameters with aliased modules (cnet's norm3 = downsample.1) listed once, as
// PyTorch's parameters() does: pass these, not module.parameters(), to optimisers and to
// clip_grad_norm_, which would otherwise update or scale the shared tensors twice.
std::vector<torch::Tensor> UniqueParameters(const torch::nn::Module& module);
// Number of distinct parameter elements (12,598,114 for the released configuration).
int64_t CountUniqueParameters(const torch::nn::Module& module);

}  // namespace igev::stereo
