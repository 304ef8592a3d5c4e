#include "stereo/stereo_modules.h"

#include <ATen/Parallel.h>

#include <cmath>
#include <string>

#include "io/base/check.h"
#include "stereo/core/heads.h"
#include "stereo/core/sampling.h"
#include "stereo/core/submodule.h"

namespace igev::stereo {
namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace {

torch::Tensor Relu_(torch::Tensor x) { return core::InPlaceAllowed() ? torch::relu_(x) : torch::relu(x); }

// _make_layer(dim, stride): [ResidualBlock(in, dim, stride), ResidualBlock(dim, dim, 1)].
nn::Sequential MakeLayer(int64_t in, int64_t dim, int64_t stride) {
  return nn::Sequential(ResidualBlock(in, dim, stride), ResidualBlock(dim, dim, 1));
}

// Linear interpolation of row[0..length) at p, zeros outside (grid_sample, zeros padding,
// align_corners=True, on a (1, length) image).
inline float Sample1D(const float* row, int64_t length, float p) {
  if (!std::isfinite(p)) return 0.f;
  const float p0 = std::floor(p);
  const float w1 = p - p0;
  const float w0 = 1.f - w1;
  if (p0 < -1.f || p0 > static_cast<float>(length)) return 0.f;
  const int64_t i0 = static_cast<int64_t>(p0);
  const int64_t i1 = i0 + 1;
  float v = 0.f;
  if (i0 >= 0 && i0 < length) v += row[i0] * w0;
  if (i1 >= 0 && i1 < length) v += row[i1] * w1;
  return v;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
ResidualBlockImpl::ResidualBlockImpl(int64_t in_planes, int64_t planes, int64_t stride) {
  conv1 = register_module("conv1", core::PlainConv2d(in_planes, planes, 3, stride, 1));
  conv2 = register_module("conv2", core::PlainConv2d(planes, planes, 3, 1, 1));
  norm1 = register_module("norm1", nn::BatchNorm2d(planes));
  norm2 = register_module("norm2", nn::BatchNorm2d(planes));
  if (!(stride == 1 && in_planes == planes)) {
    // Python: self.norm3 = BatchNorm2d(planes); self.downsample = Sequential(Conv2d 1×1, self.norm3).
    norm3 = register_module("norm3", nn::BatchNorm2d(planes));
    downsample_conv_ = core::PlainConv2d(in_planes, planes, 1, stride, 0);
    downsample = register_module("downsample", nn::Sequential(downsample_conv_, norm3));
  }
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x) {
  if (!is_training() && core::InPlaceAllowed()) {
    torch::Tensor y = fold1_.Forward(x, conv1, norm1).relu_();
    y = fold2_.Forward(y, conv2, norm2).relu_();
    if (downsample) return y.add_(fold3_.Forward(x, downsample_conv_, norm3)).relu_();
    return y.add_(x).relu_();
  }
  torch::Tensor y = Relu_(norm1->forward(conv1->forward(x)));
  y = Relu_(norm2->forward(conv2->forward(y)));
  const torch::Tensor shortcut = downsample ? downsample->forward(x) : x;
  if (core::InPlaceAllowed()) return y.add_(shortcut).relu_();
  return torch::relu(shortcut + y);
}

// ---------------------------------------------------------------------------------------------
MultiBasicEncoderImpl::MultiBasicEncoderImpl(std::array<int64_t, 3> hidden_dims, std::array<int64_t, 3> context_dims) {
  const std::array<std::array<int64_t, 3>, 2> output_dim = {hidden_dims, context_dims};
  norm1 = register_module("norm1", nn::BatchNorm2d(64));
  conv1 = register_module("conv1", core::PlainConv2d(3, 64, 7, /*stride=1 + (downsample > 2)=*/1, 3));
  layer1 = register_module("layer1", MakeLayer(64, 64, 1));
  layer2 = register_module("layer2", MakeLayer(64, 96, 2));
  layer3 = register_module("layer3", MakeLayer(96, 128, 2));
  layer4 = register_module("layer4", MakeLayer(128, 128, 2));
  layer5 = register_module("layer5", MakeLayer(128, 128, 2));
  outputs04 = register_module("outputs04", nn::ModuleList());
  outputs08 = register_module("outputs08", nn::ModuleList());
  outputs16 = register_module("outputs16", nn::ModuleList());
  for (const auto& dim : output_dim) outputs04->push_back(nn::Sequential(ResidualBlock(128, 128, 1), core::PlainConv2d(128, dim[2], 3, 1, 1)));
  for (const auto& dim : output_dim) outputs08->push_back(nn::Sequential(ResidualBlock(128, 128, 1), core::PlainConv2d(128, dim[1], 3, 1, 1)));
  for (const auto& dim : output_dim) outputs16->push_back(core::PlainConv2d(128, dim[0], 3, 1, 1));
}

ContextLevels MultiBasicEncoderImpl::forward(const torch::Tensor& input, int num_layers) {
  THROW_CHECK(num_layers >= 1 && num_layers <= 3) << "MultiBasicEncoder num_layers must be 1..3";
  torch::Tensor x = !is_training() && core::InPlaceAllowed() ? fold1_.Forward(input, conv1, norm1).relu_()
                                                              : Relu_(norm1->forward(conv1->forward(input)));
  x = layer1->forward(x);
  x = layer2->forward(x);
  x = layer3->forward(x);
  ContextLevels out;
  auto heads = [](nn::ModuleList& list, const torch::Tensor& in) {
    std::array<torch::Tensor, 2> result;
    for (size_t k = 0; k < 2; ++k) {
      const auto& m = list[k];
      if (auto* seq = m->as<nn::SequentialImpl>()) {
        result[k] = seq->forward(in);
      } else {
        result[k] = m->as<nn::Conv2dImpl>()->forward(in);
      }
    }
    return result;
  };
  out.push_back(heads(outputs04, x));
  if (num_layers == 1) return out;
  const torch::Tensor y = layer4->forward(x);
  out.push_back(heads(outputs08, y));
  if (num_layers == 2) return out;
  const torch::Tensor z = layer5->forward(y);
  out.push_back(heads(outputs16, z));
  return out;
}

// ---------------------------------------------------------------------------------------------
torch::Tensor BuildGwcVolumeReference(const torch::Tensor& left, const torch::Tensor& right, int64_t max_disp,
                                      int64_t num_groups) {
  THROW_CHECK(left.dim() == 4 && left.sizes() == right.sizes()) << "gwc volume: left and right must be the same (B,C,h,w), got "
                                                                << left.sizes() << " and " << right.sizes();
  const int64_t b = left.size(0), c = left.size(1), h = left.size(2), w = left.size(3);
  THROW_CHECK(c % num_groups == 0) << "gwc volume: " << c << " channels do not split into " << num_groups << " groups";
  auto groupwise = [&](const torch::Tensor& f1, const torch::Tensor& f2) {
    return (f1 * f2).view({b, num_groups, c / num_groups, h, f1.size(3)}).mean(2);
  };
  // Python fills a zero volume slice by slice; stacking the zero-extended slices is the same and
  // stays out-of-place for autograd.
  std::vector<torch::Tensor> slices;
  slices.reserve(max_disp);
  for (int64_t i = 0; i < max_disp; ++i) {
    if (i == 0) {
      slices.push_back(groupwise(left, right));
    } else if (i < w) {
      const torch::Tensor cost = groupwise(left.narrow(3, i, w - i), right.narrow(3, 0, w - i));
      slices.push_back(F::pad(cost, F::PadFuncOptions({i, 0})));
    } else {
      slices.push_back(torch::zeros({b, num_groups, h, w}, left.options()));
    }
  }
  return torch::stack(slices, 2).contiguous();
}

torch::Tensor BuildGwcVolumeFused(const torch::Tensor& left, const torch::Tensor& right, int64_t max_disp,
                                  int64_t num_groups) {
  THROW_CHECK(left.dim() == 4 && left.sizes() == right.sizes()) << "gwc volume: left and right must be the same (B,C,h,w), got "
                                                                << left.sizes() << " and " << right.sizes();
  THROW_CHECK(left.device().is_cpu() && left.scalar_type() == torch::kFloat32 && right.scalar_type() == torch::kFloat32)
      << "BuildGwcVolumeFused runs on float32 CPU tensors";
  const int64_t b = left.size(0), c = left.size(1), h = left.size(2), w = left.size(3);
  THROW_CHECK(c % num_groups == 0) << "gwc volume: " << c << " channels do not split into " << num_groups << " groups";
  const int64_t cpg = c / num_groups;
  // (B,h,w,C): the channels of one pixel are contiguous.
  const torch::Tensor l = left.detach().permute({0, 2, 3, 1}).contiguous();
  const torch::Tensor r = right.detach().permute({0, 2, 3, 1}).contiguous();
  torch::Tensor out = torch::zeros({b, num_groups, max_disp, h, w}, left.options().requires_grad(false));
  const float* lp = l.data_ptr<float>();
  const float* rp = r.data_ptr<float>();
  float* op = out.data_ptr<float>();
  const float inv = 1.f / static_cast<float>(cpg);
  at::parallel_for(0, b * h, 1, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const int64_t bi = row / h, y = row % h;
      const float* lrow = lp + row * w * c;
      const float* rrow = rp + row * w * c;
      for (int64_t x = 0; x < w; ++x) {
        const float* lx = lrow + x * c;
        const int64_t d_end = std::min(max_disp, x + 1);
        for (int64_t d = 0; d < d_end; ++d) {
          const float* rx = rrow + (x - d) * c;
          for (int64_t g = 0; g < num_groups; ++g) {
            float acc = 0.f;
            const float* a = lx + g * cpg;
            const float* bb = rx + g * cpg;
            for (int64_t j = 0; j < cpg; ++j) acc += a[j] * bb[j];
            // Python: mean over the group = sum / cpg.
            op[(((bi * num_groups + g) * max_disp + d) * h + y) * w + x] = acc * inv;
          }
        }
      }
    }
  });
  return out;
}

torch::Tensor DisparityRegression(const torch::Tensor& prob) {
  THROW_CHECK_EQ(prob.dim(), 4) << "disparity_regression expects (B,D,h,w)";
  const int64_t d = prob.size(1);
  const torch::Tensor values = torch::arange(0, d, prob.options()).view({1, d, 1, 1});
  return torch::sum(prob * values, 1, true);
}

// ---------------------------------------------------------------------------------------------
CombinedGeoEncodingVolume::CombinedGeoEncodingVolume(const torch::Tensor& match_left, const torch::Tensor& match_right,
                                                     const torch::Tensor& geo_volume, int64_t num_levels, int64_t radius)
    : num_levels_(num_levels), radius_(radius) {
  THROW_CHECK(num_levels >= 1 && radius >= 0) << "Combined_Geo_Encoding_Volume: num_levels >= 1, radius >= 0";
  THROW_CHECK(match_left.dim() == 4 && match_left.sizes() == match_right.sizes())
      << "matching features must be two (B,C,h,w) maps of one size, got " << match_left.sizes() << " and "
      << match_right.sizes();
  THROW_CHECK(geo_volume.dim() == 5 && geo_volume.size(0) == match_left.size(0) &&
              geo_volume.size(3) == match_left.size(2) && geo_volume.size(4) == match_left.size(3))
      << "geometry volume must be (B,Cg,D,h,w) on the features' grid, got " << geo_volume.sizes();
  batch_ = match_left.size(0);
  height_ = match_left.size(2);
  width_ = match_left.size(3);
  geo_channels_ = geo_volume.size(1);
  const int64_t n = batch_ * height_ * width_;
  const int64_t d = geo_volume.size(2);

  // All-pairs correlation: einsum('aijk,aijh->ajkh') = per row y, L(w×C) · R(C×w).
  // float32 (Python: .float()), or float64 when the inputs are.
  const auto dtype = match_left.scalar_type() == torch::kFloat64 ? torch::kFloat64 : torch::kFloat32;
  const torch::Tensor l = match_left.to(dtype).permute({0, 2, 3, 1});   // (B,h,w,C)
  const torch::Tensor r = match_right.to(dtype).permute({0, 2, 1, 3});  // (B,h,C,w)
  torch::Tensor init_corr = torch::matmul(l, r).reshape({n, width_}).contiguous();
  torch::Tensor geo = geo_volume.to(dtype).permute({0, 3, 4, 1, 2}).reshape({n, geo_channels_, d}).contiguous();

  // avg_pool2d(kernel [1,2], stride [1,2]) over the last axis (odd lengths drop the last entry).
  auto pool = [](const torch::Tensor& v) {
    const int64_t half = v.size(-1) / 2;
    std::vector<int64_t> shape(v.sizes().begin(), v.sizes().end());
    shape.back() = half;
    shape.push_back(2);
    return v.narrow(-1, 0, 2 * half).reshape(shape).mean(-1).contiguous();
  };
  geo_pyramid_.push_back(geo);
  init_corr_pyramid_.push_back(init_corr);
  for (int64_t i = 1; i < num_levels; ++i) {
    geo_pyramid_.push_back(pool(geo_pyramid_.back()));
    init_corr_pyramid_.push_back(pool(init_corr_pyramid_.back()));
  }
}

torch::Tensor CombinedGeoEncodingVolume::operator()(const torch::Tensor& disp, bool fused) const {
  THROW_CHECK(disp.dim() == 4 && disp.size(0) == batch_ && disp.size(1) == 1 && disp.size(2) == height_ &&
              disp.size(3) == width_)
      << "lookup disp must be (B,1,h,w) = (" << batch_ << ",1," << height_ << "," << width_ << "), got " << disp.sizes();
  return fused ? LookupFused(disp) : LookupReference(disp);
}

torch::Tensor CombinedGeoEncodingVolume::LookupReference(const torch::Tensor& disp) const {
  const int64_t n = batch_ * height_ * width_;
  const int64_t k = 2 * radius_ + 1;
  const auto opts = geo_pyramid_[0].options().requires_grad(false);
  const torch::Tensor dx = torch::linspace(-radius_, radius_, k, opts).view({1, k});
  const torch::Tensor flat_disp = disp.detach().to(geo_pyramid_[0].scalar_type()).permute({0, 2, 3, 1}).reshape({n, 1});
  const torch::Tensor coords =
      torch::arange(width_, opts).view({1, 1, width_}).expand({batch_, height_, width_}).reshape({n, 1});
  std::vector<torch::Tensor> out;
  for (int64_t i = 0; i < num_levels_; ++i) {
    const double scale = static_cast<double>(int64_t{1} << i);
    const torch::Tensor& geo = geo_pyramid_[i];
    const torch::Tensor x0 = dx + flat_disp / scale;  // (n, k)
    const torch::Tensor geo_positions = x0.unsqueeze(1).expand({n, geo_channels_, k}).reshape({n * geo_channels_, k});
    out.push_back(core::LinearLookup1D(geo.reshape({n * geo_channels_, geo.size(2)}), geo_positions).view({n, -1}));
    const torch::Tensor init_x0 = coords / scale - flat_disp / scale + dx;
    out.push_back(core::LinearLookup1D(init_corr_pyramid_[i], init_x0));
  }
  return torch::cat(out, 1).view({batch_, height_, width_, -1}).permute({0, 3, 1, 2});
}

torch::Tensor CombinedGeoEncodingVolume::LookupFused(const torch::Tensor& disp) const {
  THROW_CHECK(geo_pyramid_[0].device().is_cpu() && geo_pyramid_[0].scalar_type() == torch::kFloat32)
      << "the fused lookup runs on float32 CPU tensors";
  const int64_t n = batch_ * height_ * width_;
  const int64_t k = 2 * radius_ + 1;
  const int64_t channels = this->channels();
  const torch::Tensor flat_disp = disp.detach().to(torch::kCPU, torch::kFloat32).permute({0, 2, 3, 1}).contiguous();
  torch::Tensor out = torch::empty({n, channels}, geo_pyramid_[0].options().requires_grad(false));
  const float* dp = flat_disp.data_ptr<float>();
  float* op = out.data_ptr<float>();
  std::vector<const float*> geo_ptr, corr_ptr;
  std::vector<int64_t> geo_len, corr_len;
  for (int64_t i = 0; i < num_levels_; ++i) {
    geo_ptr.push_back(geo_pyramid_[i].data_ptr<float>());
    geo_len.push_back(geo_pyramid_[i].size(2));
    corr_ptr.push_back(init_corr_pyramid_[i].data_ptr<float>());
    corr_len.push_back(init_corr_pyramid_[i].size(1));
  }
  const int64_t cg = geo_channels_, w = width_, r = radius_;
  at::parallel_for(0, n, 256, [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) {
      const float d = dp[p];
      const float x = static_cast<float>(p % w);
      float* o = op + p * channels;
      for (int64_t i = 0; i < num_levels_; ++i) {
        const float scale = static_cast<float>(int64_t{1} << i);
        const float base = d / scale;
        const int64_t lg = geo_len[i];
        for (int64_t c = 0; c < cg; ++c) {
          const float* row = geo_ptr[i] + (p * cg + c) * lg;
          for (int64_t j = 0; j < k; ++j) *o++ = Sample1D(row, lg, static_cast<float>(j - r) + base);
        }
        const int64_t lc = corr_len[i];
        const float* row = corr_ptr[i] + p * lc;
        const float start = x / scale - base;
        for (int64_t j = 0; j < k; ++j) *o++ = Sample1D(row, lc, start + static_cast<float>(j - r));
      }
    }
  });
  return out.view({batch_, height_, width_, channels}).permute({0, 3, 1, 2});
}

// ---------------------------------------------------------------------------------------------
InputPadder::InputPadder(int64_t height, int64_t width, int64_t divis_by) : height_(height), width_(width) {
  THROW_CHECK(height > 0 && width > 0 && divis_by > 0) << "InputPadder: bad size " << height << "x" << width;
  // Python: pad_ht = (((ht // divis_by) + 1) * divis_by - ht) % divis_by, 'sintel' split.
  const int64_t pad_ht = (((height / divis_by) + 1) * divis_by - height) % divis_by;
  const int64_t pad_wd = (((width / divis_by) + 1) * divis_by - width) % divis_by;
  left_ = pad_wd / 2;
  right_ = pad_wd - pad_wd / 2;
  top_ = pad_ht / 2;
  bottom_ = pad_ht - pad_ht / 2;
}

torch::Tensor InputPadder::Pad(const torch::Tensor& x) const {
  THROW_CHECK(x.dim() == 4 && x.size(2) == height_ && x.size(3) == width_)
      << "InputPadder made for " << height_ << "x" << width_ << " got " << x.sizes();
  if (IsIdentity()) return x;
  return F::pad(x, F::PadFuncOptions({left_, right_, top_, bottom_}).mode(torch::kReplicate));
}

torch::Tensor InputPadder::Unpad(const torch::Tensor& x) const {
  THROW_CHECK(x.dim() >= 2 && x.size(-2) == padded_height() && x.size(-1) == padded_width())
      << "InputPadder::Unpad expects (..., " << padded_height() << ", " << padded_width() << "), got " << x.sizes();
  if (IsIdentity()) return x;
  return x.narrow(-2, top_, height_).narrow(-1, left_, width_);
}

}  // namespace igev::stereo
