#include "mvs/igev_mvs.h"

#include <optional>

#include "io/base/check.h"
#include "stereo/core/autocast.h"
#include "stereo/core/forward_util.h"
#include "stereo/core/heads.h"
#include "stereo/core/sampling.h"

namespace igev::mvs {
namespace nn = torch::nn;
namespace F = torch::nn::functional;

void IGEVMVSOptions::Check() const {
  CheckInference("IGEVMVSOptions");
  THROW_CHECK(num_samples >= 8 && num_samples % 8 == 0) << "IGEVMVSOptions.num_samples must be a positive multiple of 8, got "
                                                         << num_samples;
  THROW_CHECK_GE(depth_chunk, 0) << "IGEVMVSOptions.depth_chunk";
  THROW_CHECK_GE(confidence_radius, 0) << "IGEVMVSOptions.confidence_radius";
}

using core::Bf16Autocast;
using core::F32;

namespace {

// L2 normalisation over channels with no epsilon (the Python code: x / torch.norm(x, 2, 1, True)).
torch::Tensor L2Normalize(const torch::Tensor& x) { return x / x.norm(2, {1}, true); }

// The sample indices 0..D−1 as (1,D,1,1), in the dtype and device of `like`.
torch::Tensor SampleIndices(int64_t num_samples, const torch::Tensor& like) {
  return torch::arange(0, num_samples, 1, like.options()).view({1, num_samples, 1, 1});
}

}  // namespace

IGEVMVSImpl::IGEVMVSImpl(const IGEVMVSOptions& options) : options_(options) {
  options_.Check();
  const int64_t d = options_.num_samples;
  core::UpdateBlockOptions update;
  update.cor_planes = 2 * (2 * 4 + 1) * 2;  // 2 levels × 9 taps × 2 volumes = 36
  update.fused_gru = options_.fused_gru;
  update.winograd = options_.winograd;
  update_block = register_module("update_block", core::BasicMultiUpdateBlock(update));
  conv_hidden_1 = register_module("conv_hidden_1", core::PlainConv2d(d, 128, 3, 1, 1));
  conv_hidden_2 = register_module("conv_hidden_2", core::PlainConv2d(128, 128, 3, 2, 1));
  conv_hidden_4 = register_module("conv_hidden_4", core::PlainConv2d(128, 128, 3, 2, 1));
  core::FeatureOptions feature_options;
  feature_options.stem_activation = options_.stem_activation;
  feature = register_module("feature", core::Feature(feature_options));
  stem_2 = register_module("stem_2", core::Stem(3, 32, 2));
  stem_4 = register_module("stem_4", core::Stem(32, 48, 2));
  conv = register_module("conv", core::BasicConvIN(core::ConvOpts(96, 48, 3, 1, 1)));
  desc = register_module("desc", core::PlainConv2d(48, 48, 1, 1, 0));
  spx = register_module("spx", core::SpxHead());
  spx_2 = register_module("spx_2", core::Conv2xIN(core::Conv2xOptions(32, 32)));
  spx_4 = register_module("spx_4", core::Stem(96, 32, 1));
  // depth_initialization has no parameters (DepthInitialization() below).
  pixel_view_weight = register_module("pixel_view_weight", PixelViewWeight(1));
  corr_stem = register_module("corr_stem", core::BasicConv(core::ConvOpts(1, 8, 3, 1, 1, /*is_3d=*/true)));
  corr_feature_att = register_module("corr_feature_att", core::FeatureAtt(8, 96));
  cost_agg = register_module("cost_agg", core::Hourglass(8, 1));
  spx_2_gru = register_module("spx_2_gru", core::Conv2x(core::Conv2xOptions(32, 32)));
  spx_gru = register_module("spx_gru", core::SpxHead());
}

void IGEVMVSImpl::set_iterations(int iterations) {
  THROW_CHECK_GE(iterations, 1) << "iterations";
  options_.iterations = iterations;
}

torch::Tensor IGEVMVSImpl::UpsampleDisp(const torch::Tensor& disp, const torch::Tensor& mask_feat_4,
                                        const torch::Tensor& stem_2x) {
  const torch::Tensor xspx = spx_2_gru->forward(mask_feat_4, stem_2x);
  const torch::Tensor spx_pred = torch::softmax(spx_gru->forward(xspx), 1);
  return core::ContextUpsample(disp, spx_pred).unsqueeze(1);
}

// ---- forward() and its stages.

struct IGEVMVSImpl::ViewFeatures {
  std::vector<torch::Tensor> ref_feature;   // the reference view's pyramid; [0] joined with its stem_4 output
  torch::Tensor stem_2x;                    // the reference view's 1/2-resolution stem
  torch::Tensor match_left;                 // L2-normalised matching descriptors of the reference
  std::vector<torch::Tensor> match_rights;  // ... and of each source view
  torch::Tensor spx_pred;                   // upsampling weights of the initial estimate
};

struct IGEVMVSImpl::GeometryEncoding {
  std::optional<CorrBlock1DCostVolume> lookup;  // pyramids of the correlation volume and the GEV
  torch::Tensor probability;                    // softmax of the GEV over the D samples
  torch::Tensor disp_init;                      // (B,1,h,w) soft-argmin in sample units 0..D−1
  std::vector<torch::Tensor> net;               // initial hidden states of the three GRU levels
};

namespace {

void CheckForwardInputs(const torch::Tensor& images, const torch::Tensor& proj, const torch::Tensor& depth_min,
                        const torch::Tensor& depth_max) {
  THROW_CHECK(images.dim() == 5 && images.size(2) == 3) << "images must be (B,V,3,H,W), got " << images.sizes();
  const int64_t batch = images.size(0), num_views = images.size(1);
  const int64_t height = images.size(3), width = images.size(4);
  THROW_CHECK_GE(batch, 1) << "batch size";
  THROW_CHECK_GE(num_views, 2) << "IGEV-MVS needs a reference and at least one source view";
  THROW_CHECK(height >= 32 && width >= 32) << "images must be at least 32×32, got " << height << "×" << width;
  THROW_CHECK(proj.dim() == 4 && proj.size(0) == batch && proj.size(1) == num_views && proj.size(2) == 4 &&
              proj.size(3) == 4)
      << "proj must be (B,V,4,4) = " << batch << "," << num_views << ",4,4, got " << proj.sizes();
  THROW_CHECK(depth_min.numel() == batch && depth_max.numel() == batch)
      << "depth_min/depth_max must hold one value per sample (" << batch << "), got " << depth_min.sizes() << " and "
      << depth_max.sizes();
  const torch::Tensor dmin = depth_min.detach().to(torch::kCPU, torch::kFloat64).reshape({batch});
  const torch::Tensor dmax = depth_max.detach().to(torch::kCPU, torch::kFloat64).reshape({batch});
  THROW_CHECK((dmin > 0).all().item<bool>() && (dmax > dmin).all().item<bool>())
      << "need 0 < depth_min < depth_max per sample, got depth_min " << dmin << " depth_max " << dmax;
}

}  // namespace

IGEVMVSOutput IGEVMVSImpl::forward(const torch::Tensor& images, const torch::Tensor& proj,
                                   const torch::Tensor& depth_min, const torch::Tensor& depth_max, bool test_mode,
                                   IGEVMVSTrace* trace) {
  CheckForwardInputs(images, proj, depth_min, depth_max);
  const int64_t batch = images.size(0), num_views = images.size(1);
  const int64_t height = images.size(3), width = images.size(4);
  timings_ = IGEVMVSTimings();
  cpu_timings_ = IGEVMVSTimings();
  // 3-D volumes stay NCDHW: LibTorch 1.13's oneDNN 3-D convolutions are faster in it than in
  // channels-last-3d here (measured 2.6x on the hourglass's stride-2 convolution).
  const core::TensorLayout layout{
      options_.channels_last ? torch::MemoryFormat::ChannelsLast : torch::MemoryFormat::Contiguous,
      torch::MemoryFormat::Contiguous};
  ForwardContext ctx(conv_hidden_1->weight.device(), layout, trace, timing_, options_.bf16);

  // Padded at the bottom and right to multiples of 32, which keeps the projections valid.
  const int64_t padded_h = (height + 31) / 32 * 32, padded_w = (width + 31) / 32 * 32;
  torch::Tensor imgs = images.to(ctx.device, torch::kFloat32).flatten(0, 1);  // (B·V, 3, H, W)
  if (padded_h != height || padded_w != width) {
    imgs = F::pad(imgs, F::PadFuncOptions({0, padded_w - width, 0, padded_h - height}).mode(torch::kReplicate));
  }
  const torch::Tensor dmin = depth_min.to(ctx.device, torch::kFloat32).reshape({batch});
  const torch::Tensor dmax = depth_max.to(ctx.device, torch::kFloat32).reshape({batch});

  ViewFeatures features = ExtractFeatures(ctx.layout(imgs), batch, num_views, ctx);
  ctx.clock.AddLap(&timings_.features, &cpu_timings_.features);
  const torch::Tensor init_corr_volume = BuildCostVolume(&features, proj.to(ctx.device), dmin, dmax, ctx);
  ctx.clock.AddLap(&timings_.cost_volume, &cpu_timings_.cost_volume);
  GeometryEncoding geometry = EncodeGeometry(init_corr_volume, features.ref_feature, ctx);
  features.ref_feature.clear();
  ctx.clock.AddLap(&timings_.regularisation, &cpu_timings_.regularisation);
  IGEVMVSOutput out = RunUpdates(&geometry, features.stem_2x, height, width, test_mode, ctx);
  const double scale = 1.0 / static_cast<double>(options_.num_samples - 1);
  out.init_index =
      (core::ContextUpsample(geometry.disp_init, features.spx_pred).unsqueeze(1) * scale).narrow(2, 0, height).narrow(3, 0, width);
  out.depth = IndexToDepth(out.index, dmin, dmax);
  out.confidence =
      Confidence(geometry.probability, out.index_quarter, padded_h, padded_w).narrow(2, 0, height).narrow(3, 0, width);
  ctx.clock.AddLap(&timings_.upsampling, &cpu_timings_.upsampling);
  if (timing_) {
    timings_.total = ctx.clock.TotalWallSeconds();
    cpu_timings_.total = ctx.clock.TotalCpuSeconds();
  }
  return out;
}

// The feature network on all views as one batch (as Feature does with its view(B·V, ...)), the
// stems per view, the matching descriptors and the initial estimate's upsampling weights. float32
// in bf16 mode too: measured slower in bf16 on IGEV-Stereo's identical feature network and stems.
IGEVMVSImpl::ViewFeatures IGEVMVSImpl::ExtractFeatures(const torch::Tensor& imgs, int64_t batch, int64_t num_views,
                                                       ForwardContext& ctx) {
  const core::TensorLayout& cl = ctx.layout;
  std::vector<torch::Tensor> features = feature->forward(imgs);
  for (size_t k = 0; k < features.size(); ++k) {
    features[k] = F32(features[k]).unflatten(0, {batch, num_views});
    ctx.trace("hook.feature#0.out" + std::to_string(k), features[k]);
  }
  ViewFeatures out;
  for (const torch::Tensor& f : features) out.ref_feature.push_back(cl(f.select(1, 0)));
  const torch::Tensor imgs5 = imgs.unflatten(0, {batch, num_views});

  // Stems, per view (view 0 first, as in the Python code).
  std::vector<torch::Tensor> src_features;
  for (int64_t v = 0; v < num_views; ++v) {
    torch::Tensor s2 = stem_2->forward(cl(imgs5.select(1, v)));
    torch::Tensor s4 = stem_4->forward(s2);
    s2 = F32(s2);
    s4 = F32(s4);
    ctx.trace("hook.stem_2#" + std::to_string(v) + ".out", s2);
    ctx.trace("hook.stem_4#" + std::to_string(v) + ".out", s4);
    if (v == 0) {
      out.stem_2x = s2;
      out.ref_feature[0] = cl(torch::cat({out.ref_feature[0], s4}, 1));
    } else {
      src_features.push_back(cl(torch::cat({cl(features[0].select(1, v)), s4}, 1)));
    }
  }
  features.clear();

  // Matching descriptors, L2-normalised over channels.
  out.match_left = L2Normalize(F32(desc->forward(conv->forward(out.ref_feature[0]))));
  for (const torch::Tensor& src : src_features) {
    out.match_rights.push_back(L2Normalize(F32(desc->forward(conv->forward(src)))));
  }
  src_features.clear();

  // Upsampling weights of the initial estimate.
  torch::Tensor xspx = spx_4->forward(out.ref_feature[0]);
  ctx.trace("hook.spx_4#0.out", xspx);
  xspx = spx_2->forward(xspx, out.stem_2x);
  ctx.trace("hook.spx_2#0.out", xspx);
  xspx = spx->forward(xspx);
  ctx.trace("hook.spx#0.out", xspx);
  out.spx_pred = torch::softmax(F32(xspx), 1);
  return out;
}

// The plane sweep: D samples evenly spaced in inverse depth, each source's group correlation with
// the reference, averaged with the learned per-pixel view weights (fp32 in the Python code too).
// Consumes the matching descriptors.
torch::Tensor IGEVMVSImpl::BuildCostVolume(ViewFeatures* features, const torch::Tensor& proj_all,
                                           const torch::Tensor& dmin, const torch::Tensor& dmax, ForwardContext& ctx) {
  const torch::Tensor& match_left = features->match_left;
  const int64_t batch = match_left.size(0), h = match_left.size(2), w = match_left.size(3);
  const torch::Tensor inv_min = (1.0 / dmin).view({batch, 1, 1, 1});
  const torch::Tensor inv_max = (1.0 / dmax).view({batch, 1, 1, 1});
  const torch::Tensor depth_samples = DepthInitialization(inv_min, inv_max, options_.num_samples, h, w);
  const bool use_fused =
      options_.cost_volume == CostVolumeMode::kFused ||
      (options_.cost_volume == CostVolumeMode::kAuto && ctx.device.is_cpu() && !torch::GradMode::is_enabled());
  if (use_fused) {
    THROW_CHECK(ctx.device.is_cpu()) << "CostVolumeMode::kFused runs on CPU only";
    THROW_CHECK(!torch::GradMode::is_enabled()) << "CostVolumeMode::kFused has no autograd; use kReference to train";
  }
  const torch::Tensor ref_proj = proj_all.select(1, 0);
  torch::Tensor correlation_sum;
  torch::Tensor view_weight_sum;
  for (size_t j = 0; j < features->match_rights.size(); ++j) {
    const torch::Tensor& match_right = features->match_rights[j];
    const torch::Tensor rel = RelativeProjection(proj_all.select(1, static_cast<int64_t>(j) + 1), ref_proj).to(ctx.device);
    torch::Tensor correlation =
        use_fused ? GroupCorrelationFused(match_left, match_right, rel, depth_samples)
                  : GroupCorrelationReference(match_left, match_right, rel, depth_samples, options_.depth_chunk);
    const torch::Tensor view_weight = pixel_view_weight->forward(correlation).unsqueeze(1);  // (B,1,1,h,w)
    ctx.trace("hook.pixel_view_weight#" + std::to_string(j) + ".in0", correlation);
    ctx.trace("hook.pixel_view_weight#" + std::to_string(j) + ".out", view_weight.squeeze(1));
    if (!correlation_sum.defined()) {
      correlation_sum = correlation * view_weight;
      view_weight_sum = view_weight + 1e-5;
    } else {
      correlation_sum = correlation_sum + correlation * view_weight;
      view_weight_sum = view_weight_sum + view_weight;
    }
  }
  features->match_rights.clear();
  features->match_left = torch::Tensor();
  const torch::Tensor init_corr_volume = correlation_sum / view_weight_sum;  // (B,1,D,h,w)
  ctx.trace("hook.corr_stem#0.in0", init_corr_volume);
  return init_corr_volume;
}

// Regularisation into the geometry encoding volume, its soft-argmin (the initial estimate) and the
// GRU's initial hidden states from the GEV (IGEV-MVS has no context network).
IGEVMVSImpl::GeometryEncoding IGEVMVSImpl::EncodeGeometry(const torch::Tensor& init_corr_volume,
                                                          const std::vector<torch::Tensor>& ref_feature,
                                                          ForwardContext& ctx) {
  const core::TensorLayout& cl = ctx.layout;
  GeometryEncoding out;
  torch::Tensor corr = corr_stem->forward(cl(init_corr_volume));
  ctx.trace("hook.corr_stem#0.out", corr);
  corr = corr_feature_att->forward(corr, ref_feature[0]);
  ctx.trace("hook.corr_feature_att#0.out", corr);
  const torch::Tensor regularized = cost_agg->forward(corr, ref_feature);  // (B,1,D,h,w)
  corr = torch::Tensor();
  ctx.trace("hook.cost_agg#0.out", regularized);
  const torch::Tensor gev = regularized.squeeze(1).contiguous();  // (B,D,h,w)

  // In bf16 the hidden states stay bfloat16: the update block consumes them under autocast.
  ctx.autocast.On();
  const torch::Tensor hidden_1 = conv_hidden_1->forward(cl(gev));
  const torch::Tensor hidden_2 = conv_hidden_2->forward(hidden_1);
  const torch::Tensor hidden_4 = conv_hidden_4->forward(hidden_2);
  ctx.trace("hook.conv_hidden_1#0.out", hidden_1);
  ctx.trace("hook.conv_hidden_2#0.out", hidden_2);
  ctx.trace("hook.conv_hidden_4#0.out", hidden_4);
  out.net = {torch::tanh(hidden_1), torch::tanh(hidden_2), torch::tanh(hidden_4)};
  ctx.autocast.Off();

  out.probability = torch::softmax(gev, 1);
  out.disp_init = torch::sum(SampleIndices(options_.num_samples, out.probability) * out.probability, 1, true);
  out.lookup.emplace(init_corr_volume, regularized, /*radius=*/4);
  return out;
}

// The ConvGRU iterations (the lookup and the index accumulation in float32; the update block under
// autocast in bf16). With adaptive_threshold > 0 the loop ends after the first iteration, from
// adaptive_min_iterations on, whose mean |update| is below the threshold (in depth samples).
// Fills indices, index, index_quarter, iterations_run and last_mean_update.
IGEVMVSOutput IGEVMVSImpl::RunUpdates(GeometryEncoding* geometry, const torch::Tensor& stem_2x, int64_t height,
                                      int64_t width, bool test_mode, ForwardContext& ctx) {
  const core::TensorLayout& cl = ctx.layout;
  const int iterations = options_.iterations;
  const CorrBlock1DCostVolume& corr_fn = *geometry->lookup;
  std::vector<torch::Tensor> net = std::move(geometry->net);
  IGEVMVSOutput out;
  const double scale = 1.0 / static_cast<double>(options_.num_samples - 1);
  torch::Tensor disp = geometry->disp_init;
  const bool keep_all = !test_mode || options_.keep_all_iterations;
  const bool adaptive = options_.adaptive_threshold > 0;
  for (int itr = 0; itr < iterations; ++itr) {
    disp = disp.detach();
    const torch::Tensor lookup = cl(corr_fn(disp));
    const bool traced = ctx.trace.enabled() && (itr == 0 || itr == iterations - 1);
    const std::string tag = "#" + std::to_string(itr);
    if (traced) ctx.trace("hook.update_block.encoder" + tag + ".in0", disp);
    const torch::Tensor disp_in = cl(disp);
    torch::Tensor motion, mask_feat_4;
    ctx.autocast.On();
    net = update_block->UpdateHidden(std::move(net), {}, lookup, disp_in, traced ? &motion : nullptr);
    const torch::Tensor delta = F32(update_block->DeltaDisp(net[0]));
    out.iterations_run = itr + 1;
    out.last_mean_update = delta.detach().abs().mean().item<double>();
    const bool converged =
        adaptive && itr + 1 >= options_.adaptive_min_iterations && out.last_mean_update < options_.adaptive_threshold;
    const bool last = itr == iterations - 1 || converged;
    // mask_feat_4 only feeds the upsampling: skipped when this iteration's prediction is not
    // upsampled (test mode), which changes no number.
    if (keep_all || last || traced) mask_feat_4 = F32(update_block->MaskFeatures(net[0]));
    ctx.autocast.Off();
    if (traced) {
      for (size_t k = 0; k < net.size(); ++k) ctx.trace("hook.update_block" + tag + ".out0." + std::to_string(k), net[k]);
      ctx.trace("hook.update_block" + tag + ".out1", mask_feat_4);
      ctx.trace("hook.update_block" + tag + ".out2", delta);
      ctx.trace("hook.update_block.encoder" + tag + ".out", motion);
    }
    disp = disp + delta;
    // The last iteration's time excludes its upsampling, which counts as `upsampling`.
    if (last) ctx.clock.AppendLap(&timings_.iterations, &cpu_timings_.iterations);
    if (keep_all || last) {
      torch::Tensor disp_up = UpsampleDisp(disp, mask_feat_4, stem_2x) * scale;
      out.indices.push_back(disp_up.narrow(2, 0, height).narrow(3, 0, width));
    }
    if (last) break;
    ctx.clock.AppendLap(&timings_.iterations, &cpu_timings_.iterations);
  }
  out.index = out.indices.back();
  out.index_quarter = disp;
  return out;
}

// The probability mass of the GEV within ±confidence_radius samples of the final 1/4-resolution
// estimate, bilinearly upsampled to the padded input size.
torch::Tensor IGEVMVSImpl::Confidence(const torch::Tensor& probability, const torch::Tensor& index_quarter,
                                      int64_t padded_h, int64_t padded_w) const {
  torch::NoGradGuard no_grad;
  const torch::Tensor dist = (SampleIndices(options_.num_samples, probability) - index_quarter.detach()).abs();
  const torch::Tensor mass = (probability.detach() * (dist <= options_.confidence_radius + 1e-6)).sum(1, true);
  return F::interpolate(mass, F::InterpolateFuncOptions()
                                  .size(std::vector<int64_t>{padded_h, padded_w})
                                  .mode(torch::kBilinear)
                                  .align_corners(false))
      .clamp(0.0, 1.0);
}

torch::Tensor IndexToDepth(const torch::Tensor& index, const torch::Tensor& depth_min, const torch::Tensor& depth_max) {
  const int64_t batch = index.size(0);
  const torch::Tensor inv_min = (1.0 / depth_min.to(index.device(), torch::kFloat64)).reshape({batch, 1, 1, 1});
  const torch::Tensor inv_max = (1.0 / depth_max.to(index.device(), torch::kFloat64)).reshape({batch, 1, 1, 1});
  return (1.0 / (inv_max + index.to(torch::kFloat64) * (inv_min - inv_max))).to(torch::kFloat32);
}

torch::Tensor DepthToIndex(const torch::Tensor& depth, const torch::Tensor& depth_min, const torch::Tensor& depth_max) {
  const int64_t batch = depth.size(0);
  const torch::Tensor inv_min = (1.0 / depth_min.to(depth.device(), torch::kFloat32)).reshape({batch, 1, 1, 1});
  const torch::Tensor inv_max = (1.0 / depth_max.to(depth.device(), torch::kFloat32)).reshape({batch, 1, 1, 1});
  return (1.0 / (depth + 1e-5) - inv_max) / (inv_min - inv_max);
}

torch::Tensor QuarterResolutionProjection(const torch::Tensor& intrinsics, const torch::Tensor& extrinsics) {
  THROW_CHECK(intrinsics.dim() == 4 && intrinsics.size(2) == 3 && intrinsics.size(3) == 3)
      << "intrinsics must be (B,V,3,3), got " << intrinsics.sizes();
  THROW_CHECK(extrinsics.dim() == 4 && extrinsics.size(2) == 4 && extrinsics.size(3) == 4 &&
              extrinsics.size(0) == intrinsics.size(0) && extrinsics.size(1) == intrinsics.size(1))
      << "extrinsics must be (B,V,4,4) matching the intrinsics, got " << extrinsics.sizes();
  torch::Tensor k = intrinsics.clone();
  k.narrow(2, 0, 2).mul_(0.25);
  torch::Tensor proj = extrinsics.clone();
  proj.narrow(2, 0, 3).narrow(3, 0, 4).copy_(torch::matmul(k, extrinsics.narrow(2, 0, 3).narrow(3, 0, 4)));
  return proj;
}

}  // namespace igev::mvs
