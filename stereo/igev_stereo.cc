#include "stereo/igev_stereo.h"

#include <torch/cuda.h>

#include <ctime>
#include <unordered_set>

#include "io/base/check.h"
#include "io/base/progress.h"
#include "stereo/core/autocast.h"
#include "stereo/core/heads.h"
#include "stereo/core/sampling.h"
#include "stereo/core/fast_ops.h"

namespace igev::stereo {
namespace nn = torch::nn;
namespace F = torch::nn::functional;
using core::Bf16Autocast;
using core::CatChannels;
using core::F32;

void IGEVStereoOptions::Check() const {
  THROW_CHECK_GE(iterations, 1) << "IGEVStereoOptions.iterations";
  THROW_CHECK(max_disp >= 32 && max_disp % 32 == 0)
      << "IGEVStereoOptions.max_disp must be a positive multiple of 32 (the hourglass halves max_disp/4 three times), got "
      << max_disp;
  for (int64_t d : hidden_dims) THROW_CHECK_GT(d, 0) << "IGEVStereoOptions.hidden_dims";
  THROW_CHECK_GE(corr_levels, 1) << "IGEVStereoOptions.corr_levels";
  THROW_CHECK_GE(corr_radius, 0) << "IGEVStereoOptions.corr_radius";
  THROW_CHECK(n_gru_layers >= 1 && n_gru_layers <= 3) << "IGEVStereoOptions.n_gru_layers must be 1..3, got " << n_gru_layers;
  THROW_CHECK(!mixed_precision) << "IGEVStereoOptions.mixed_precision: only float32 inference is implemented";
  THROW_CHECK_GE(adaptive_threshold, 0.0) << "IGEVStereoOptions.adaptive_threshold";
  THROW_CHECK_GE(adaptive_min_iterations, 1) << "IGEVStereoOptions.adaptive_min_iterations";
}

namespace {

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Wall-clock and process CPU time of a stage, added to the member `slot` of both timing structs
// when enabled (CUDA work is synchronised first).
class StageTimer {
 public:
  StageTimer(bool enabled, const torch::Device& device, IGEVStereoTimings* wall, IGEVStereoTimings* cpu)
      : enabled_(enabled), cuda_(device.is_cuda()), wall_(wall), cpu_(cpu), cpu_start_(ProcessCpuSeconds()) {}
  void Lap(double IGEVStereoTimings::*slot) {
    if (!enabled_) return;
    if (cuda_) torch::cuda::synchronize();
    wall_->*slot += timer_.ElapsedSeconds();
    const double now = ProcessCpuSeconds();
    cpu_->*slot += now - cpu_start_;
    cpu_start_ = now;
    timer_.Restart();
  }

 private:
  bool enabled_, cuda_;
  IGEVStereoTimings* wall_;
  IGEVStereoTimings* cpu_;
  double cpu_start_;
  Timer timer_;
};

}  // namespace

IGEVStereoImpl::IGEVStereoImpl(const IGEVStereoOptions& options) : options_(options) {
  options_.Check();
  const auto& hd = options_.hidden_dims;
  const std::array<int64_t, 3> context_dims = hd;  // IGEVStereo: context_dims = args.hidden_dims
  cnet = register_module("cnet", MultiBasicEncoder(hd, context_dims));
  core::UpdateBlockOptions update;
  update.cor_planes = options_.corr_levels * (2 * options_.corr_radius + 1) * (8 + 1);
  update.hidden_dims = hd;
  update.n_gru_layers = options_.n_gru_layers;
  update.fused_gru = options_.fused_gru;
  update.winograd = options_.winograd;
  update_block = register_module("update_block", core::BasicMultiUpdateBlock(update));
  context_zqr_convs = register_module("context_zqr_convs", nn::ModuleList());
  for (int i = 0; i < options_.n_gru_layers; ++i) {
    context_zqr_convs->push_back(core::PlainConv2d(context_dims[i], hd[i] * 3, 3, 1, 1));
  }
  core::FeatureOptions feature_options;
  feature_options.stem_activation = core::StemActivation::kReLU6;  // act1(bn1(conv_stem(x)))
  feature = register_module("feature", core::Feature(feature_options));
  stem_2 = register_module("stem_2", core::Stem(3, 32, 2));
  stem_4 = register_module("stem_4", core::Stem(32, 48, 2));
  spx = register_module("spx", core::SpxHead());
  spx_2 = register_module("spx_2", core::Conv2xIN(core::Conv2xOptions(24, 32)));
  spx_4 = register_module("spx_4", core::Stem(96, 24, 1));
  spx_2_gru = register_module("spx_2_gru", core::Conv2x(core::Conv2xOptions(32, 32)));
  spx_gru = register_module("spx_gru", core::SpxHead());
  conv = register_module("conv", core::BasicConvIN(core::ConvOpts(96, 96, 3, 1, 1)));
  desc = register_module("desc", core::PlainConv2d(96, 96, 1, 1, 0));
  corr_stem = register_module("corr_stem", core::BasicConv(core::ConvOpts(8, 8, 3, 1, 1, /*is_3d=*/true)));
  corr_feature_att = register_module("corr_feature_att", core::FeatureAtt(8, 96));
  cost_agg = register_module("cost_agg", core::Hourglass(8, 8));
  classifier = register_module("classifier", nn::Conv3d(nn::Conv3dOptions(8, 1, 3).stride(1).padding(1).bias(false)));
}

void IGEVStereoImpl::set_iterations(int iterations) {
  THROW_CHECK_GE(iterations, 1) << "iterations";
  options_.iterations = iterations;
}

torch::Tensor IGEVStereoImpl::UpsampleDisp(const torch::Tensor& disp, const torch::Tensor& mask_feat_4,
                                           const torch::Tensor& stem_2x) {
  const torch::Tensor xspx = spx_2_gru->forward(mask_feat_4, stem_2x);
  const torch::Tensor spx_pred = torch::softmax(spx_gru->forward(xspx), 1);
  return core::ContextUpsample(disp * 4., spx_pred).unsqueeze(1);
}

IGEVStereoOutput IGEVStereoImpl::forward(const torch::Tensor& left, const torch::Tensor& right, bool test_mode,
                                         IGEVStereoTrace* trace) {
  THROW_CHECK(left.dim() == 4 && left.size(1) == 3) << "left image must be (B,3,H,W), got " << left.sizes();
  THROW_CHECK(left.sizes() == right.sizes()) << "left and right images differ in size: " << left.sizes() << " vs "
                                             << right.sizes();
  THROW_CHECK(left.size(0) >= 1 && left.size(2) >= 1 && left.size(3) >= 1) << "empty input " << left.sizes();
  const int64_t batch = left.size(0);
  const InputPadder padder(left.size(2), left.size(3), 32);
  const auto device = desc->weight.device();
  // float32 as the authors' evaluation; float64 weights run everything in float64 (a debugging aid).
  const auto dtype = desc->weight.scalar_type() == torch::kFloat64 ? torch::kFloat64 : torch::kFloat32;
  const bool training = is_training();
  const auto fmt2d = options_.channels_last ? torch::MemoryFormat::ChannelsLast : torch::MemoryFormat::Contiguous;
  const auto fmt3d = options_.channels_last_3d ? torch::MemoryFormat::ChannelsLast3d : torch::MemoryFormat::Contiguous;
  auto cl = [&](const torch::Tensor& x) { return x.contiguous(x.dim() == 5 ? fmt3d : fmt2d); };
  auto record = [&](const std::string& name, const torch::Tensor& x) {
    if (trace != nullptr) (*trace)[name] = x.detach().contiguous().clone();
  };
  const bool fused = options_.volume_mode == VolumeMode::kFused ||
                     (options_.volume_mode == VolumeMode::kAuto && device.is_cpu() && !torch::GradMode::is_enabled() &&
                      dtype == torch::kFloat32);
  if (fused) {
    THROW_CHECK(device.is_cpu()) << "VolumeMode::kFused runs on CPU only";
    THROW_CHECK(!torch::GradMode::is_enabled()) << "VolumeMode::kFused has no autograd; use kReference to train";
  }
  timings_ = IGEVStereoTimings();
  cpu_timings_ = IGEVStereoTimings();
  Timer total_timer;
  const double cpu_start = ProcessCpuSeconds();
  StageTimer stage(timing_, device, &timings_, &cpu_timings_);
  // bf16 (CPU only): the 2-D convolution stages run under autocast; what leaves them is cast to
  // float32 (F32).
  Bf16Autocast autocast(options_.bf16 && device.is_cpu());

  // ---- Normalisation 2·(x/255) − 1 of the padded 0..255 images (padding commutes with it).
  auto normalise = [&](const torch::Tensor& image) {
    return cl(padder.Pad(image.to(device, dtype)).div(255.0).mul(2.0).sub(1.0));
  };
  const torch::Tensor image1 = normalise(left);
  const torch::Tensor image2 = normalise(right);

  // ---- Features. In training BatchNorm sees each image's batch alone, as the two Python calls;
  // in eval the two calls are independent per sample, so one batched call gives the same numbers.
  // The features stay float32 in bf16 mode too: measured slower in bf16 (1248x384: 2.95 s against
  // 2.6 s; batch norms, instance norms and casts outweigh the faster convolutions).
  std::vector<torch::Tensor> features_left, features_right;
  if (training) {
    features_left = feature->forward(image1);
    features_right = feature->forward(image2);
  } else {
    for (const torch::Tensor& f : feature->forward(torch::cat({image1, image2}, 0))) {
      features_left.push_back(f.narrow(0, 0, batch));
      features_right.push_back(f.narrow(0, batch, batch));
    }
  }
  for (size_t k = 0; k < features_left.size(); ++k) {
    record("hook.feature#0.out" + std::to_string(k), features_left[k]);
    record("hook.feature#1.out" + std::to_string(k), features_right[k]);
  }
  // The stems and the matching head have only instance norms: batching left and right is exact.
  const torch::Tensor stem_2xy = F32(stem_2->forward(torch::cat({image1, image2}, 0)));
  const torch::Tensor stem_4xy = F32(stem_4->forward(stem_2xy));
  for (torch::Tensor& f : features_left) f = F32(f);
  for (torch::Tensor& f : features_right) f = F32(f);
  const torch::Tensor stem_2x = stem_2xy.narrow(0, 0, batch);
  record("hook.stem_2#0.out", stem_2x);
  record("hook.stem_4#0.out", stem_4xy.narrow(0, 0, batch));
  record("hook.stem_2#1.out", stem_2xy.narrow(0, batch, batch));
  record("hook.stem_4#1.out", stem_4xy.narrow(0, batch, batch));
  features_left[0] = cl(CatChannels({features_left[0], stem_4xy.narrow(0, 0, batch)}));
  features_right[0] = cl(CatChannels({features_right[0], stem_4xy.narrow(0, batch, batch)}));
  for (size_t k = 1; k < features_left.size(); ++k) features_left[k] = cl(features_left[k]);
  const torch::Tensor match = desc->forward(conv->forward(torch::cat({features_left[0], features_right[0]}, 0)));
  const torch::Tensor match_left = match.narrow(0, 0, batch).to(dtype);
  const torch::Tensor match_right = match.narrow(0, batch, batch).to(dtype);
  features_right.clear();
  stage.Lap(&IGEVStereoTimings::features);

  // ---- Group-wise correlation volume, regularisation, initial disparity.
  const int64_t num_disp = options_.max_disp / 4;
  torch::Tensor gwc_volume = fused ? BuildGwcVolumeFused(match_left, match_right, num_disp, 8)
                                   : BuildGwcVolumeReference(match_left, match_right, num_disp, 8);
  stage.Lap(&IGEVStereoTimings::cost_volume);
  gwc_volume = corr_stem->forward(cl(gwc_volume));
  record("hook.corr_stem#0.out", gwc_volume);
  gwc_volume = corr_feature_att->forward(gwc_volume, features_left[0]);
  record("hook.corr_feature_att#0.out", gwc_volume);
  const torch::Tensor geo_encoding_volume = cost_agg->forward(gwc_volume, features_left);
  gwc_volume = torch::Tensor();
  record("hook.cost_agg#0.out", geo_encoding_volume);
  const torch::Tensor cls = classifier->forward(geo_encoding_volume);
  record("hook.classifier#0.out", cls);
  const torch::Tensor prob = torch::softmax(cls.squeeze(1), 1);
  const torch::Tensor init_disp = DisparityRegression(prob);  // (B,1,h,w), 1/4-res pixels
  stage.Lap(&IGEVStereoTimings::aggregation);

  // ---- Upsampling weights of the initial disparity (Python: only when not test_mode).
  torch::Tensor spx_pred;
  if (!test_mode) {
    torch::Tensor xspx = spx_4->forward(features_left[0]);
    record("hook.spx_4#0.out", xspx);
    xspx = spx_2->forward(xspx, stem_2x);
    record("hook.spx_2#0.out", xspx);
    xspx = spx->forward(xspx);
    record("hook.spx#0.out", xspx);
    spx_pred = torch::softmax(xspx, 1);
  }
  features_left.clear();

  // ---- Context network: hidden states (tanh) and per-level GRU context terms (relu → zqr conv).
  const int n_layers = options_.n_gru_layers;
  // In bf16 the hidden states and context terms stay bfloat16 (the update block consumes them).
  autocast.On();
  const ContextLevels cnet_list = cnet->forward(image1, n_layers);
  std::vector<torch::Tensor> net_list;
  std::vector<core::GruContext> context;
  for (int i = 0; i < n_layers; ++i) {
    record("hook.cnet#0.out" + std::to_string(i) + ".0", cnet_list[i][0]);
    record("hook.cnet#0.out" + std::to_string(i) + ".1", cnet_list[i][1]);
    net_list.push_back(cl(torch::tanh(cnet_list[i][0])));
    // zqr conv split into its (cz, cr, cq) output thirds: three convolutions that write each term
    // in the GRU's memory format, instead of one conv and three strided copies.
    const auto* zqr = context_zqr_convs[i]->as<nn::Conv2dImpl>();
    const torch::Tensor inp = torch::relu(cnet_list[i][1]);
    const int64_t chunk = zqr->options.out_channels() / 3;
    auto third = [&](int64_t k) {
      return F::conv2d(inp, zqr->weight.narrow(0, k * chunk, chunk),
                       F::Conv2dFuncOptions().bias(zqr->bias.narrow(0, k * chunk, chunk)).padding(1));
    };
    core::GruContext c;
    c.cz = cl(third(0));
    c.cr = cl(third(1));
    c.cq = cl(third(2));
    context.push_back(std::move(c));
  }
  autocast.Off();
  stage.Lap(&IGEVStereoTimings::context);

  // ---- Combined geometry encoding volume (float32, outside autocast in the Python code).
  const CombinedGeoEncodingVolume geo_fn(match_left, match_right, geo_encoding_volume.to(dtype),
                                         options_.corr_levels, options_.corr_radius);
  stage.Lap(&IGEVStereoTimings::geo_volume);

  // ---- GRU iterations (lookups and the disparity accumulation in float32; the update block under
  // autocast in bf16). With adaptive_threshold > 0 the loop ends after the first iteration, from
  // adaptive_min_iterations on, whose mean |update| is below the threshold (full-resolution px).
  IGEVStereoOutput out;
  const bool keep_all = !test_mode || options_.keep_all_iterations;
  const int iters = options_.iterations;
  const bool adaptive = options_.adaptive_threshold > 0;
  torch::Tensor disp = init_disp;
  for (int itr = 0; itr < iters; ++itr) {
    disp = disp.detach();
    const torch::Tensor geo_feat = cl(geo_fn(disp, fused));
    stage.Lap(&IGEVStereoTimings::lookup);
    const bool traced = trace != nullptr && (itr == 0 || itr == iters - 1);
    const std::string tag = "#" + std::to_string(itr);
    if (traced) record("hook.update_block.encoder" + tag + ".in0", disp);
    const torch::Tensor disp_in = cl(disp);
    torch::Tensor delta_disp, mask_feat_4, motion;
    autocast.On();
    net_list = update_block->UpdateHidden(std::move(net_list), context, geo_feat, disp_in, traced ? &motion : nullptr);
    // The update block's heads; mask_feat_4 only feeds the upsampling, so it is skipped when the
    // prediction of this iteration is not upsampled (test mode), which changes no number.
    delta_disp = F32(update_block->DeltaDisp(net_list[0]));
    out.iterations_run = itr + 1;
    out.last_mean_update = 4.0 * delta_disp.detach().abs().mean().item<double>();
    const bool converged =
        adaptive && itr + 1 >= options_.adaptive_min_iterations && out.last_mean_update < options_.adaptive_threshold;
    const bool last = itr == iters - 1 || converged;
    const bool upsample = keep_all || last;
    if (upsample || traced) mask_feat_4 = F32(update_block->MaskFeatures(net_list[0]));
    autocast.Off();
    if (traced) {
      for (size_t k = 0; k < net_list.size(); ++k) {
        record("hook.update_block" + tag + ".out0." + std::to_string(k), net_list[k]);
      }
      record("hook.update_block" + tag + ".out1", mask_feat_4);
      record("hook.update_block" + tag + ".out2", delta_disp);
      record("hook.update_block.encoder" + tag + ".out", motion);
    }
    disp = disp + delta_disp;
    stage.Lap(&IGEVStereoTimings::update);
    if (!upsample) continue;
    out.disparities.push_back(padder.Unpad(UpsampleDisp(disp, mask_feat_4, stem_2x)));
    stage.Lap(&IGEVStereoTimings::upsample);
    if (last) break;
  }
  out.disparity = out.disparities.back();
  out.disparity_quarter = disp;
  if (!test_mode) {
    out.init_disparity = padder.Unpad(core::ContextUpsample(init_disp * 4., spx_pred.to(dtype)).unsqueeze(1));
    stage.Lap(&IGEVStereoTimings::upsample);
  }
  timings_.total = total_timer.ElapsedSeconds();
  cpu_timings_.total = ProcessCpuSeconds() - cpu_start;
  return out;
}

std::vector<torch::Tensor> UniqueParameters(const torch::nn::Module& module) {
  std::unordered_set<const void*> seen;
  std::vector<torch::Tensor> out;
  for (const torch::Tensor& p : module.parameters()) {
    if (seen.insert(p.unsafeGetTensorImpl()).second) out.push_back(p);
  }
  return out;
}

int64_t CountUniqueParameters(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const torch::Tensor& p : UniqueParameters(module)) n += p.numel();
  return n;
}

}  // namespace igev::stereo
