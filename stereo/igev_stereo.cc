#include "stereo/igev_stereo.h"

#include <unordered_set>

#include "io/base/check.h"
#include "stereo/core/autocast.h"
#include "stereo/core/forward_util.h"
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
  CheckInference("IGEVStereoOptions");
  THROW_CHECK(max_disp >= 32 && max_disp % 32 == 0)
      << "IGEVStereoOptions.max_disp must be a positive multiple of 32 (the hourglass halves max_disp/4 three times), got "
      << max_disp;
  for (int64_t d : hidden_dims) THROW_CHECK_GT(d, 0) << "IGEVStereoOptions.hidden_dims";
  THROW_CHECK_GE(corr_levels, 1) << "IGEVStereoOptions.corr_levels";
  THROW_CHECK_GE(corr_radius, 0) << "IGEVStereoOptions.corr_radius";
  THROW_CHECK(n_gru_layers >= 1 && n_gru_layers <= 3) << "IGEVStereoOptions.n_gru_layers must be 1..3, got " << n_gru_layers;
  THROW_CHECK(!mixed_precision) << "IGEVStereoOptions.mixed_precision: only float32 inference is implemented";
}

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

// ---- forward() and its stages.

// core::ForwardContext with the dtype the volumes are built in.
struct IGEVStereoImpl::ForwardContext : core::ForwardContext {
  ForwardContext(const torch::Device& d, const core::TensorLayout& l, IGEVStereoTrace* t, bool timing, bool bf16,
                 torch::ScalarType type)
      : core::ForwardContext(d, l, t, timing, bf16), dtype(type) {}
  torch::ScalarType dtype;
};

struct IGEVStereoImpl::PairFeatures {
  std::vector<torch::Tensor> left;       // the left image's pyramid; [0] joined with its stem_4 output
  torch::Tensor stem_2x;                 // the left image's 1/2-resolution stem
  torch::Tensor match_left, match_right;  // matching descriptors
};

struct IGEVStereoImpl::GruContext {
  std::vector<torch::Tensor> net;          // initial hidden states (tanh of the context network)
  std::vector<core::GruContext> context;  // per-level context terms of the gates
};

IGEVStereoOutput IGEVStereoImpl::forward(const torch::Tensor& left, const torch::Tensor& right, bool test_mode,
                                         IGEVStereoTrace* trace) {
  THROW_CHECK(left.dim() == 4 && left.size(1) == 3) << "left image must be (B,3,H,W), got " << left.sizes();
  THROW_CHECK(left.sizes() == right.sizes()) << "left and right images differ in size: " << left.sizes() << " vs "
                                             << right.sizes();
  THROW_CHECK(left.size(0) >= 1 && left.size(2) >= 1 && left.size(3) >= 1) << "empty input " << left.sizes();
  const InputPadder padder(left.size(2), left.size(3), 32);
  // float32 as the authors' evaluation; float64 weights run everything in float64 (a debugging aid).
  const auto dtype = desc->weight.scalar_type() == torch::kFloat64 ? torch::kFloat64 : torch::kFloat32;
  const auto device = desc->weight.device();
  const bool fused = options_.volume_mode == VolumeMode::kFused ||
                     (options_.volume_mode == VolumeMode::kAuto && device.is_cpu() && !torch::GradMode::is_enabled() &&
                      dtype == torch::kFloat32);
  if (fused) {
    THROW_CHECK(device.is_cpu()) << "VolumeMode::kFused runs on CPU only";
    THROW_CHECK(!torch::GradMode::is_enabled()) << "VolumeMode::kFused has no autograd; use kReference to train";
  }
  timings_ = IGEVStereoTimings();
  cpu_timings_ = IGEVStereoTimings();
  const core::TensorLayout layout{
      options_.channels_last ? torch::MemoryFormat::ChannelsLast : torch::MemoryFormat::Contiguous,
      options_.channels_last_3d ? torch::MemoryFormat::ChannelsLast3d : torch::MemoryFormat::Contiguous};
  ForwardContext ctx(device, layout, trace, timing_, options_.bf16, dtype);

  // Normalisation 2·(x/255) − 1 of the padded 0..255 images (padding commutes with it).
  auto normalise = [&](const torch::Tensor& image) {
    return ctx.layout(padder.Pad(image.to(device, dtype)).div(255.0).mul(2.0).sub(1.0));
  };
  const torch::Tensor image1 = normalise(left);
  const torch::Tensor image2 = normalise(right);

  PairFeatures features = ExtractFeatures(image1, image2, ctx);
  ctx.clock.AddLap(&timings_.features, &cpu_timings_.features);

  // Group-wise correlation volume, regularisation into the geometry encoding volume, initial disparity.
  const int64_t num_disp = options_.max_disp / 4;
  torch::Tensor gwc_volume = fused ? BuildGwcVolumeFused(features.match_left, features.match_right, num_disp, 8)
                                   : BuildGwcVolumeReference(features.match_left, features.match_right, num_disp, 8);
  ctx.clock.AddLap(&timings_.cost_volume, &cpu_timings_.cost_volume);
  torch::Tensor init_disp;
  const torch::Tensor geo_encoding_volume = EncodeGeometry(std::move(gwc_volume), features.left, &init_disp, ctx);
  ctx.clock.AddLap(&timings_.aggregation, &cpu_timings_.aggregation);

  // Upsampling weights of the initial disparity (Python: only when not test_mode).
  torch::Tensor spx_pred;
  if (!test_mode) spx_pred = InitialUpsamplingWeights(features.left[0], features.stem_2x, ctx);
  features.left.clear();

  GruContext gru = ContextNetwork(image1, ctx);
  ctx.clock.AddLap(&timings_.context, &cpu_timings_.context);

  // Combined geometry encoding volume (float32, outside autocast in the Python code).
  const CombinedGeoEncodingVolume geo_fn(features.match_left, features.match_right, geo_encoding_volume.to(dtype),
                                         options_.corr_levels, options_.corr_radius);
  ctx.clock.AddLap(&timings_.geo_volume, &cpu_timings_.geo_volume);

  IGEVStereoOutput out = RunUpdates(geo_fn, fused, std::move(gru), init_disp, features.stem_2x, padder, test_mode, ctx);
  if (!test_mode) {
    out.init_disparity = padder.Unpad(core::ContextUpsample(init_disp * 4., spx_pred.to(dtype)).unsqueeze(1));
    ctx.clock.AddLap(&timings_.upsample, &cpu_timings_.upsample);
  }
  timings_.total = ctx.clock.TotalWallSeconds();
  cpu_timings_.total = ctx.clock.TotalCpuSeconds();
  return out;
}

// The feature network, the stems and the matching descriptors of both images. In training
// BatchNorm sees each image's batch alone, as the two Python calls; in eval the two calls are
// independent per sample, so one batched call gives the same numbers. The features stay float32
// in bf16 mode too: measured slower in bf16 (batch norms, instance norms and casts outweigh the
// faster convolutions).
IGEVStereoImpl::PairFeatures IGEVStereoImpl::ExtractFeatures(const torch::Tensor& image1, const torch::Tensor& image2,
                                                             ForwardContext& ctx) {
  const core::TensorLayout& cl = ctx.layout;
  const int64_t batch = image1.size(0);
  std::vector<torch::Tensor> features_left, features_right;
  if (is_training()) {
    features_left = feature->forward(image1);
    features_right = feature->forward(image2);
  } else {
    for (const torch::Tensor& f : feature->forward(torch::cat({image1, image2}, 0))) {
      features_left.push_back(f.narrow(0, 0, batch));
      features_right.push_back(f.narrow(0, batch, batch));
    }
  }
  for (size_t k = 0; k < features_left.size(); ++k) {
    ctx.trace("hook.feature#0.out" + std::to_string(k), features_left[k]);
    ctx.trace("hook.feature#1.out" + std::to_string(k), features_right[k]);
  }
  // The stems and the matching head have only instance norms: batching left and right is exact.
  const torch::Tensor stem_2xy = F32(stem_2->forward(torch::cat({image1, image2}, 0)));
  const torch::Tensor stem_4xy = F32(stem_4->forward(stem_2xy));
  for (torch::Tensor& f : features_left) f = F32(f);
  for (torch::Tensor& f : features_right) f = F32(f);
  PairFeatures out;
  out.stem_2x = stem_2xy.narrow(0, 0, batch);
  ctx.trace("hook.stem_2#0.out", out.stem_2x);
  ctx.trace("hook.stem_4#0.out", stem_4xy.narrow(0, 0, batch));
  ctx.trace("hook.stem_2#1.out", stem_2xy.narrow(0, batch, batch));
  ctx.trace("hook.stem_4#1.out", stem_4xy.narrow(0, batch, batch));
  features_left[0] = cl(CatChannels({features_left[0], stem_4xy.narrow(0, 0, batch)}));
  features_right[0] = cl(CatChannels({features_right[0], stem_4xy.narrow(0, batch, batch)}));
  for (size_t k = 1; k < features_left.size(); ++k) features_left[k] = cl(features_left[k]);
  const torch::Tensor match = desc->forward(conv->forward(torch::cat({features_left[0], features_right[0]}, 0)));
  out.match_left = match.narrow(0, 0, batch).to(ctx.dtype);
  out.match_right = match.narrow(0, batch, batch).to(ctx.dtype);
  out.left = std::move(features_left);
  return out;
}

// corr_stem, the feature attention and the hourglass turn the correlation volume into the geometry
// encoding volume; its classifier's soft-argmin is the initial disparity (1/4-res pixels).
torch::Tensor IGEVStereoImpl::EncodeGeometry(torch::Tensor gwc_volume, const std::vector<torch::Tensor>& features_left,
                                             torch::Tensor* init_disp, ForwardContext& ctx) {
  gwc_volume = corr_stem->forward(ctx.layout(gwc_volume));
  ctx.trace("hook.corr_stem#0.out", gwc_volume);
  gwc_volume = corr_feature_att->forward(gwc_volume, features_left[0]);
  ctx.trace("hook.corr_feature_att#0.out", gwc_volume);
  const torch::Tensor geo_encoding_volume = cost_agg->forward(gwc_volume, features_left);
  gwc_volume = torch::Tensor();
  ctx.trace("hook.cost_agg#0.out", geo_encoding_volume);
  const torch::Tensor cls = classifier->forward(geo_encoding_volume);
  ctx.trace("hook.classifier#0.out", cls);
  const torch::Tensor prob = torch::softmax(cls.squeeze(1), 1);
  *init_disp = DisparityRegression(prob);  // (B,1,h,w)
  return geo_encoding_volume;
}

torch::Tensor IGEVStereoImpl::InitialUpsamplingWeights(const torch::Tensor& feature_4x, const torch::Tensor& stem_2x,
                                                       ForwardContext& ctx) {
  torch::Tensor xspx = spx_4->forward(feature_4x);
  ctx.trace("hook.spx_4#0.out", xspx);
  xspx = spx_2->forward(xspx, stem_2x);
  ctx.trace("hook.spx_2#0.out", xspx);
  xspx = spx->forward(xspx);
  ctx.trace("hook.spx#0.out", xspx);
  return torch::softmax(xspx, 1);
}

// The context network: hidden states (tanh) and per-level GRU context terms (relu → zqr conv). In
// bf16 they stay bfloat16 (the update block consumes them under autocast).
IGEVStereoImpl::GruContext IGEVStereoImpl::ContextNetwork(const torch::Tensor& image1, ForwardContext& ctx) {
  const core::TensorLayout& cl = ctx.layout;
  const int n_layers = options_.n_gru_layers;
  ctx.autocast.On();
  const ContextLevels cnet_list = cnet->forward(image1, n_layers);
  GruContext out;
  for (int i = 0; i < n_layers; ++i) {
    ctx.trace("hook.cnet#0.out" + std::to_string(i) + ".0", cnet_list[i][0]);
    ctx.trace("hook.cnet#0.out" + std::to_string(i) + ".1", cnet_list[i][1]);
    out.net.push_back(cl(torch::tanh(cnet_list[i][0])));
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
    out.context.push_back(std::move(c));
  }
  ctx.autocast.Off();
  return out;
}

// The ConvGRU iterations (lookups and the disparity accumulation in float32; the update block under
// autocast in bf16). With adaptive_threshold > 0 the loop ends after the first iteration, from
// adaptive_min_iterations on, whose mean |update| is below the threshold (full-resolution px).
IGEVStereoOutput IGEVStereoImpl::RunUpdates(const CombinedGeoEncodingVolume& geo_fn, bool fused, GruContext gru,
                                            const torch::Tensor& init_disp, const torch::Tensor& stem_2x,
                                            const InputPadder& padder, bool test_mode, ForwardContext& ctx) {
  const core::TensorLayout& cl = ctx.layout;
  IGEVStereoOutput out;
  const bool keep_all = !test_mode || options_.keep_all_iterations;
  const int iters = options_.iterations;
  const bool adaptive = options_.adaptive_threshold > 0;
  std::vector<torch::Tensor> net_list = std::move(gru.net);
  torch::Tensor disp = init_disp;
  for (int itr = 0; itr < iters; ++itr) {
    disp = disp.detach();
    const torch::Tensor geo_feat = cl(geo_fn(disp, fused));
    ctx.clock.AddLap(&timings_.lookup, &cpu_timings_.lookup);
    const bool traced = ctx.trace.enabled() && (itr == 0 || itr == iters - 1);
    const std::string tag = "#" + std::to_string(itr);
    if (traced) ctx.trace("hook.update_block.encoder" + tag + ".in0", disp);
    const torch::Tensor disp_in = cl(disp);
    torch::Tensor delta_disp, mask_feat_4, motion;
    ctx.autocast.On();
    net_list = update_block->UpdateHidden(std::move(net_list), gru.context, geo_feat, disp_in, traced ? &motion : nullptr);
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
    ctx.autocast.Off();
    if (traced) {
      for (size_t k = 0; k < net_list.size(); ++k) {
        ctx.trace("hook.update_block" + tag + ".out0." + std::to_string(k), net_list[k]);
      }
      ctx.trace("hook.update_block" + tag + ".out1", mask_feat_4);
      ctx.trace("hook.update_block" + tag + ".out2", delta_disp);
      ctx.trace("hook.update_block.encoder" + tag + ".out", motion);
    }
    disp = disp + delta_disp;
    ctx.clock.AddLap(&timings_.update, &cpu_timings_.update);
    if (!upsample) continue;
    out.disparities.push_back(padder.Unpad(UpsampleDisp(disp, mask_feat_4, stem_2x)));
    ctx.clock.AddLap(&timings_.upsample, &cpu_timings_.upsample);
    if (last) break;
  }
  out.disparity = out.disparities.back();
  out.disparity_quarter = disp;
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
