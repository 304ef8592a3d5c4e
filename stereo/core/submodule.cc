#include "stereo/core/submodule.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>

#include "io/base/check.h"

namespace igev::core {
namespace nn = torch::nn;

bool InPlaceAllowed() { return !torch::GradMode::is_enabled() || c10::InferenceMode::is_enabled(); }

torch::Tensor LeakyRelu_(torch::Tensor x) {
  if (InPlaceAllowed()) return torch::leaky_relu_(x, 0.01);
  return torch::leaky_relu(x, 0.01);
}

BasicConvOptions ConvOpts(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding, bool is_3d,
                          bool deconv) {
  BasicConvOptions o(in, out);
  o.kernel_size = kernel;
  o.stride = stride;
  o.padding = padding;
  o.is_3d = is_3d;
  o.deconv = deconv;
  return o;
}

namespace {

// Registers the conv of BasicConv/BasicConv_IN under "conv" and returns it through one of the holders.
template <typename Impl>
void MakeConv(Impl* self, const BasicConvOptions& o, nn::Conv2d& c2, nn::Conv3d& c3, nn::ConvTranspose2d& d2,
              nn::ConvTranspose3d& d3) {
  THROW_CHECK(o.in_channels > 0 && o.out_channels > 0) << "BasicConv channels must be positive";
  const int64_t k = o.kernel_size, s = o.stride, p = o.padding, d = o.dilation;
  if (o.is_3d && o.deconv) {
    d3 = self->register_module("conv", nn::ConvTranspose3d(nn::ConvTranspose3dOptions(o.in_channels, o.out_channels, k)
                                                               .stride(s)
                                                               .padding(p)
                                                               .dilation(d)
                                                               .bias(false)));
  } else if (o.is_3d) {
    c3 = self->register_module(
        "conv", nn::Conv3d(nn::Conv3dOptions(o.in_channels, o.out_channels, k).stride(s).padding(p).dilation(d).bias(false)));
  } else if (o.deconv) {
    d2 = self->register_module("conv", nn::ConvTranspose2d(nn::ConvTranspose2dOptions(o.in_channels, o.out_channels, k)
                                                               .stride(s)
                                                               .padding(p)
                                                               .dilation(d)
                                                               .bias(false)));
  } else {
    c2 = self->register_module(
        "conv", nn::Conv2d(nn::Conv2dOptions(o.in_channels, o.out_channels, k).stride(s).padding(p).dilation(d).bias(false)));
  }
}

torch::Tensor RunConv(const torch::Tensor& x, nn::Conv2d& c2, nn::Conv3d& c3, nn::ConvTranspose2d& d2,
                      nn::ConvTranspose3d& d3) {
  if (c2) return c2->forward(x);
  if (c3) return c3->forward(x);
  if (d2) return d2->forward(x);
  return d3->forward(x);
}

}  // namespace

BasicConvImpl::BasicConvImpl(const BasicConvOptions& options) : options_(options) {
  MakeConv(this, options_, conv2d_, conv3d_, deconv2d_, deconv3d_);
  // Python builds the BN even when bn=False (cost_agg.conv1_up.bn is in every checkpoint).
  if (options_.is_3d) {
    bn3d_ = register_module("bn", nn::BatchNorm3d(options_.out_channels));
  } else {
    bn2d_ = register_module("bn", nn::BatchNorm2d(options_.out_channels));
  }
}

torch::Tensor BasicConvImpl::forward(torch::Tensor x) {
  x = RunConv(x, conv2d_, conv3d_, deconv2d_, deconv3d_);
  if (options_.norm) x = bn2d_ ? bn2d_->forward(x) : bn3d_->forward(x);
  if (options_.relu) x = LeakyRelu_(x);
  return x;
}

BasicConvINImpl::BasicConvINImpl(const BasicConvOptions& options) : options_(options) {
  MakeConv(this, options_, conv2d_, conv3d_, deconv2d_, deconv3d_);
}

namespace {

// In-place instance norm of float32 CPU data laid out as `batch` blocks of `pixels` × `channels`
// (channels innermost: channels-last) or `channels` × `pixels` (NCHW), in double precision with
// two passes (mean, then squared deviations), so it is as accurate as nn.InstanceNorm.
void InstanceNormKernel(float* data, int64_t batch, int64_t channels, int64_t pixels, bool channels_last, double eps) {
  if (!channels_last) {
    at::parallel_for(0, batch * channels, 1, [&](int64_t begin, int64_t end) {
      for (int64_t row = begin; row < end; ++row) {
        float* x = data + row * pixels;
        double sum = 0;
        for (int64_t i = 0; i < pixels; ++i) sum += x[i];
        const double mean = sum / static_cast<double>(pixels);
        double sq = 0;
        for (int64_t i = 0; i < pixels; ++i) {
          const double d = x[i] - mean;
          sq += d * d;
        }
        const float inv = static_cast<float>(1.0 / std::sqrt(sq / static_cast<double>(pixels) + eps));
        const float m = static_cast<float>(mean);
        for (int64_t i = 0; i < pixels; ++i) x[i] = (x[i] - m) * inv;
      }
    });
    return;
  }
  // Channels-last: per sample, fixed pixel chunks (deterministic for any thread count) with
  // per-chunk channel sums, combined in order.
  constexpr int64_t kChunks = 32;
  for (int64_t b = 0; b < batch; ++b) {
    float* base = data + b * pixels * channels;
    const int64_t chunk = (pixels + kChunks - 1) / kChunks;
    std::vector<double> partial(kChunks * channels, 0.0);
    auto chunk_sums = [&](auto&& term) {
      std::fill(partial.begin(), partial.end(), 0.0);
      at::parallel_for(0, kChunks, 1, [&](int64_t begin, int64_t end) {
        for (int64_t k = begin; k < end; ++k) {
          double* acc = partial.data() + k * channels;
          const int64_t p_end = std::min(pixels, (k + 1) * chunk);
          for (int64_t p = k * chunk; p < p_end; ++p) {
            const float* x = base + p * channels;
            for (int64_t ch = 0; ch < channels; ++ch) acc[ch] += term(x[ch], ch);
          }
        }
      });
      std::vector<double> total(channels, 0.0);
      for (int64_t k = 0; k < kChunks; ++k) {
        for (int64_t ch = 0; ch < channels; ++ch) total[ch] += partial[k * channels + ch];
      }
      return total;
    };
    std::vector<double> mean = chunk_sums([](float v, int64_t) { return static_cast<double>(v); });
    for (double& m : mean) m /= static_cast<double>(pixels);
    const std::vector<double> sq = chunk_sums([&](float v, int64_t ch) {
      const double d = v - mean[ch];
      return d * d;
    });
    std::vector<float> m(channels), inv(channels);
    for (int64_t ch = 0; ch < channels; ++ch) {
      m[ch] = static_cast<float>(mean[ch]);
      inv[ch] = static_cast<float>(1.0 / std::sqrt(sq[ch] / static_cast<double>(pixels) + eps));
    }
    at::parallel_for(0, pixels, 1024, [&](int64_t begin, int64_t end) {
      for (int64_t p = begin; p < end; ++p) {
        float* x = base + p * channels;
        for (int64_t ch = 0; ch < channels; ++ch) x[ch] = (x[ch] - m[ch]) * inv[ch];
      }
    });
  }
}

}  // namespace

torch::Tensor InstanceNorm_(torch::Tensor x, double eps) {
  // Statistics over all non-(batch, channel) axes; biased variance like nn.InstanceNorm.
  THROW_CHECK_GE(x.dim(), 3) << "instance norm needs (B,C,...)";
  if (InPlaceAllowed() && x.device().is_cpu() && x.scalar_type() == torch::kFloat32) {
    const int64_t batch = x.size(0), channels = x.size(1), pixels = x.numel() / std::max<int64_t>(1, batch * channels);
    const auto cl = x.dim() == 4 ? torch::MemoryFormat::ChannelsLast : torch::MemoryFormat::ChannelsLast3d;
    const bool is_cl = (x.dim() == 4 || x.dim() == 5) && x.is_contiguous(cl) && !x.is_contiguous();
    if (is_cl || x.is_contiguous()) {
      InstanceNormKernel(x.data_ptr<float>(), batch, channels, pixels, is_cl, eps);
      return x;
    }
  }
  std::vector<int64_t> dims;
  for (int64_t d = 2; d < x.dim(); ++d) dims.push_back(d);
  const auto [var, mean] = torch::var_mean(x, dims, /*unbiased=*/false, /*keepdim=*/true);
  return (x - mean) * torch::rsqrt(var + eps);
}

torch::Tensor BasicConvINImpl::forward(torch::Tensor x) {
  x = RunConv(x, conv2d_, conv3d_, deconv2d_, deconv3d_);
  if (options_.norm) x = InstanceNorm_(x);
  if (options_.relu) x = LeakyRelu_(x);
  return x;
}

torch::Tensor ResizeAndConcat(torch::Tensor x, const torch::Tensor& rem) {
  // Python compares the full shapes (channels included), then resizes to rem's H×W only.
  if (x.sizes() != rem.sizes()) {
    std::vector<int64_t> size(rem.sizes().begin() + 2, rem.sizes().end());
    x = torch::nn::functional::interpolate(
        x, torch::nn::functional::InterpolateFuncOptions().size(size).mode(torch::kNearest));
  }
  return torch::cat({x, rem}, 1);
}

namespace {
// conv1 / conv2 options of Conv2x (Python: kernel 4 for deconv else 3, stride 2, padding 1).
BasicConvOptions Conv2xConv1(const Conv2xOptions& o) {
  return ConvOpts(o.in_channels, o.out_channels, o.deconv ? 4 : 3, 2, 1, o.is_3d, o.deconv);
}
BasicConvOptions Conv2xConv2(const Conv2xOptions& o) {
  BasicConvOptions c = ConvOpts(2 * o.out_channels, 2 * o.out_channels, 3, 1, 1, o.is_3d, false);
  c.norm = o.norm;
  c.relu = o.relu;
  return c;
}
}  // namespace

Conv2xImpl::Conv2xImpl(const Conv2xOptions& options) {
  conv1 = register_module("conv1", BasicConv(Conv2xConv1(options)));
  conv2 = register_module("conv2", BasicConv(Conv2xConv2(options)));
}

torch::Tensor Conv2xImpl::forward(torch::Tensor x, const torch::Tensor& rem) {
  return conv2->forward(ResizeAndConcat(conv1->forward(x), rem));
}

Conv2xINImpl::Conv2xINImpl(const Conv2xOptions& options) {
  conv1 = register_module("conv1", BasicConvIN(Conv2xConv1(options)));
  conv2 = register_module("conv2", BasicConvIN(Conv2xConv2(options)));
}

torch::Tensor Conv2xINImpl::forward(torch::Tensor x, const torch::Tensor& rem) {
  return conv2->forward(ResizeAndConcat(conv1->forward(x), rem));
}

FeatureAttImpl::FeatureAttImpl(int64_t cv_chan, int64_t feat_chan) {
  feat_att = register_module("feat_att", nn::Sequential(BasicConv(ConvOpts(feat_chan, feat_chan / 2, 1, 1, 0)),
                                                        nn::Conv2d(nn::Conv2dOptions(feat_chan / 2, cv_chan, 1))));
}

torch::Tensor FeatureAttImpl::forward(const torch::Tensor& cv, const torch::Tensor& feat) {
  torch::Tensor att = feat_att->forward(feat).unsqueeze(2);
  // Keep the volume's memory format (the gate comes from a channels-last 2-D map).
  const torch::Tensor out = InPlaceAllowed() ? cv * att.sigmoid_() : torch::sigmoid(att) * cv;
  return out.contiguous(cv.suggest_memory_format());
}

HourglassImpl::HourglassImpl(int64_t c, int64_t out_channels, std::vector<int64_t> f) {
  THROW_CHECK_EQ(f.size(), 4u) << "hourglass needs 4 feature channel counts";
  auto conv3d = [](int64_t in, int64_t out, int64_t k, int64_t s, int64_t p) {
    return BasicConv(ConvOpts(in, out, k, s, p, /*is_3d=*/true));
  };
  auto deconv3d = [](int64_t in, int64_t out) { return BasicConvOptions(ConvOpts(in, out, 4, 2, 1, true, true)); };
  conv1 = register_module("conv1", nn::Sequential(conv3d(c, 2 * c, 3, 2, 1), conv3d(2 * c, 2 * c, 3, 1, 1)));
  conv2 = register_module("conv2", nn::Sequential(conv3d(2 * c, 4 * c, 3, 2, 1), conv3d(4 * c, 4 * c, 3, 1, 1)));
  conv3 = register_module("conv3", nn::Sequential(conv3d(4 * c, 6 * c, 3, 2, 1), conv3d(6 * c, 6 * c, 3, 1, 1)));
  conv3_up = register_module("conv3_up", BasicConv(deconv3d(6 * c, 4 * c)));
  conv2_up = register_module("conv2_up", BasicConv(deconv3d(4 * c, 2 * c)));
  BasicConvOptions last = deconv3d(2 * c, out_channels);
  last.norm = false;
  last.relu = false;
  conv1_up = register_module("conv1_up", BasicConv(last));
  agg_0 = register_module("agg_0", nn::Sequential(conv3d(8 * c, 4 * c, 1, 1, 0), conv3d(4 * c, 4 * c, 3, 1, 1),
                                                  conv3d(4 * c, 4 * c, 3, 1, 1)));
  agg_1 = register_module("agg_1", nn::Sequential(conv3d(4 * c, 2 * c, 1, 1, 0), conv3d(2 * c, 2 * c, 3, 1, 1),
                                                  conv3d(2 * c, 2 * c, 3, 1, 1)));
  feature_att_8 = register_module("feature_att_8", FeatureAtt(2 * c, f[1]));
  feature_att_16 = register_module("feature_att_16", FeatureAtt(4 * c, f[2]));
  feature_att_32 = register_module("feature_att_32", FeatureAtt(6 * c, f[3]));
  feature_att_up_16 = register_module("feature_att_up_16", FeatureAtt(4 * c, f[2]));
  feature_att_up_8 = register_module("feature_att_up_8", FeatureAtt(2 * c, f[1]));
}

torch::Tensor HourglassImpl::forward(const torch::Tensor& x, const std::vector<torch::Tensor>& features) {
  THROW_CHECK_EQ(features.size(), 4u) << "hourglass expects the 4-level feature list";
  THROW_CHECK(x.dim() == 5 && x.size(2) % 8 == 0 && x.size(3) % 8 == 0 && x.size(4) % 8 == 0)
      << "hourglass input must be (B,C,D,h,w) with D, h, w multiples of 8, got " << x.sizes();
  torch::Tensor c1 = feature_att_8->forward(conv1->forward(x), features[1]);
  torch::Tensor c2 = feature_att_16->forward(conv2->forward(c1), features[2]);
  torch::Tensor c3 = feature_att_32->forward(conv3->forward(c2), features[3]);

  torch::Tensor up3 = conv3_up->forward(c3);
  c2 = agg_0->forward(torch::cat({up3, c2}, 1));
  c2 = feature_att_up_16->forward(c2, features[2]);

  torch::Tensor up2 = conv2_up->forward(c2);
  c1 = agg_1->forward(torch::cat({up2, c1}, 1));
  c1 = feature_att_up_8->forward(c1, features[1]);
  return conv1_up->forward(c1);
}

}  // namespace igev::core
