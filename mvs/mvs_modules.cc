#include "mvs/mvs_modules.h"

#include <ATen/Parallel.h>

#include <cmath>

#include "io/base/check.h"
#include "stereo/core/sampling.h"

namespace igev::mvs {
namespace nn = torch::nn;
namespace F = torch::nn::functional;

torch::Tensor DepthInitialization(const torch::Tensor& inv_depth_min, const torch::Tensor& inv_depth_max,
                                  int64_t num_samples, int64_t height, int64_t width) {
  THROW_CHECK_GE(num_samples, 2) << "need at least 2 depth samples";
  const int64_t batch = inv_depth_min.size(0);
  const auto options = inv_depth_min.options().dtype(torch::kFloat32);
  // Python: index.repeat(batch, 1, h, w) / (num_sample - 1), then inv_max + s·(inv_min − inv_max), then 1/x.
  const torch::Tensor index = torch::arange(0, num_samples, 1, options).view({1, num_samples, 1, 1});
  const torch::Tensor normalized = index.expand({batch, num_samples, height, width}) / static_cast<double>(num_samples - 1);
  const torch::Tensor inv_depth = inv_depth_max + normalized * (inv_depth_min - inv_depth_max);
  return 1.0 / inv_depth;
}

torch::Tensor RelativeProjection(const torch::Tensor& src_proj, const torch::Tensor& ref_proj) {
  THROW_CHECK(src_proj.dim() == 3 && src_proj.size(1) == 4 && src_proj.size(2) == 4)
      << "projection matrices must be (B,4,4), got " << src_proj.sizes();
  THROW_CHECK(ref_proj.sizes() == src_proj.sizes()) << "ref/src projection shapes differ: " << ref_proj.sizes()
                                                    << " vs " << src_proj.sizes();
  torch::NoGradGuard no_grad;
  const torch::Tensor ref = ref_proj.to(torch::kFloat64);
  const torch::Tensor src = src_proj.to(torch::kFloat64);
  THROW_CHECK(torch::isfinite(ref).all().item<bool>() && torch::isfinite(src).all().item<bool>())
      << "projection matrices contain NaN or Inf";
  const torch::Tensor det = torch::linalg::det(ref);
  THROW_CHECK((det.abs() > 0).all().item<bool>()) << "reference projection matrix is singular";
  const torch::Tensor proj = torch::matmul(src, torch::inverse(ref));
  THROW_CHECK(torch::isfinite(proj).all().item<bool>()) << "NaN in src_proj · inverse(ref_proj)";
  return proj.to(torch::kFloat32);
}

torch::Tensor WarpingGrid(const torch::Tensor& proj, const torch::Tensor& depth_samples, int64_t src_height,
                          int64_t src_width) {
  torch::NoGradGuard no_grad;
  const int64_t batch = depth_samples.size(0), num_depth = depth_samples.size(1);
  const int64_t height = depth_samples.size(2), width = depth_samples.size(3);
  const auto options = depth_samples.options().dtype(torch::kFloat32);
  const torch::Tensor rot = proj.narrow(1, 0, 3).narrow(2, 0, 3);    // (B,3,3)
  const torch::Tensor trans = proj.narrow(1, 0, 3).narrow(2, 3, 1);  // (B,3,1)
  const std::vector<torch::Tensor> yx = torch::meshgrid({torch::arange(0, height, options), torch::arange(0, width, options)}, "ij");
  const torch::Tensor y = yx[0].reshape({height * width}) * (static_cast<double>(src_height) / height);
  const torch::Tensor x = yx[1].reshape({height * width}) * (static_cast<double>(src_width) / width);
  const torch::Tensor xyz = torch::stack({x, y, torch::ones_like(x)}).unsqueeze(0).expand({batch, 3, height * width});
  const torch::Tensor rot_xyz = torch::matmul(rot, xyz);  // (B,3,HW)
  torch::Tensor proj_xyz = rot_xyz.unsqueeze(2) * depth_samples.reshape({batch, 1, num_depth, height * width}) +
                           trans.reshape({batch, 3, 1, 1});  // (B,3,D,HW)
  // Avoid negative depth: move such points out of the image.
  const torch::Tensor invalid = proj_xyz.narrow(1, 2, 1) <= 1e-2;  // NaN counts as invalid, as in ~(z > 1e-2)
  proj_xyz.narrow(1, 0, 1).masked_fill_(invalid, static_cast<double>(width));
  proj_xyz.narrow(1, 1, 1).masked_fill_(invalid, static_cast<double>(height));
  proj_xyz.narrow(1, 2, 1).masked_fill_(invalid, 1.0);
  const torch::Tensor proj_xy = proj_xyz.narrow(1, 0, 2) / proj_xyz.narrow(1, 2, 1);  // (B,2,D,HW)
  const torch::Tensor gx = proj_xy.select(1, 0) / ((src_width - 1) / 2.0) - 1;
  const torch::Tensor gy = proj_xy.select(1, 1) / ((src_height - 1) / 2.0) - 1;
  return torch::stack({gx, gy}, 3).view({batch, num_depth, height, width, 2});
}

torch::Tensor DifferentiableWarping(const torch::Tensor& src_fea, const torch::Tensor& proj,
                                    const torch::Tensor& depth_samples, int64_t depth_chunk) {
  const int64_t batch = depth_samples.size(0), num_depth = depth_samples.size(1);
  const int64_t height = depth_samples.size(2), width = depth_samples.size(3);
  const int64_t channels = src_fea.size(1);
  const torch::Tensor grid = WarpingGrid(proj, depth_samples, src_fea.size(2), src_fea.size(3));
  if (depth_chunk <= 0 || depth_chunk >= num_depth) {
    return torch::grid_sampler(src_fea, grid.view({batch, num_depth * height, width, 2}), 0, 0, true)
        .view({batch, channels, num_depth, height, width});
  }
  std::vector<torch::Tensor> parts;
  for (int64_t d0 = 0; d0 < num_depth; d0 += depth_chunk) {
    const int64_t n = std::min(depth_chunk, num_depth - d0);
    parts.push_back(torch::grid_sampler(src_fea, grid.narrow(1, d0, n).reshape({batch, n * height, width, 2}), 0, 0, true)
                        .view({batch, channels, n, height, width}));
  }
  return torch::cat(parts, 2);
}

torch::Tensor GroupCorrelationReference(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& proj,
                                        const torch::Tensor& depth_samples, int64_t depth_chunk) {
  const int64_t batch = ref.size(0), channels = ref.size(1), height = ref.size(2), width = ref.size(3);
  const int64_t num_depth = depth_samples.size(1);
  const torch::Tensor ref5 = ref.reshape({batch, 1, channels, 1, height, width});
  if (depth_chunk <= 0 || depth_chunk >= num_depth) {
    const torch::Tensor warped = DifferentiableWarping(src, proj, depth_samples).view({batch, 1, channels, num_depth, height, width});
    return torch::mean(warped * ref5, 2);
  }
  // Chunked: only one chunk of the warped volume is alive at a time (without autograd).
  std::vector<torch::Tensor> parts;
  for (int64_t d0 = 0; d0 < num_depth; d0 += depth_chunk) {
    const int64_t n = std::min(depth_chunk, num_depth - d0);
    const torch::Tensor warped =
        DifferentiableWarping(src, proj, depth_samples.narrow(1, d0, n)).view({batch, 1, channels, n, height, width});
    parts.push_back(torch::mean(warped * ref5, 2));
  }
  return torch::cat(parts, 2);
}

namespace {

// Dot product of two float vectors with independent partial sums, so the compiler vectorises it.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void CorrelateRow(const float* src, const float* ref, int64_t channels, int64_t src_h, int64_t src_w, const float* px,
                  const float* py, int64_t count, float scale_x, float scale_y, float* out) {
  // One ref pixel at a time: ref points at its C channels; px/py hold normalised grid coordinates.
  constexpr int kLanes = 16;
  float sample[1024];
  for (int64_t i = 0; i < count; ++i) {
    // grid_sample unnormalisation with align_corners=True: (g + 1) · (size − 1)/2.
    const float ix = (px[i] + 1.f) * scale_x;
    const float iy = (py[i] + 1.f) * scale_y;
    // NaN / Inf / absurdly far coordinates read zeros (and must not reach the integer casts).
    if (!(std::fabs(ix) < 1e9f) || !(std::fabs(iy) < 1e9f)) {
      out[i] = 0.f;
      continue;
    }
    const float fx = std::floor(ix), fy = std::floor(iy);
    const int64_t x0 = static_cast<int64_t>(fx), y0 = static_cast<int64_t>(fy);
    const float wx1 = ix - fx, wx0 = 1.f - wx1, wy1 = iy - fy, wy0 = 1.f - wy1;
    const float* ref_px = ref + i * channels;
    const bool ok_x0 = x0 >= 0 && x0 < src_w, ok_x1 = x0 + 1 >= 0 && x0 + 1 < src_w;
    const bool ok_y0 = y0 >= 0 && y0 < src_h, ok_y1 = y0 + 1 >= 0 && y0 + 1 < src_h;
    if (!(ok_x0 || ok_x1) || !(ok_y0 || ok_y1)) {
      out[i] = 0.f;
      continue;
    }
    const float w[4] = {wy0 * wx0, wy0 * wx1, wy1 * wx0, wy1 * wx1};
    const bool ok[4] = {ok_y0 && ok_x0, ok_y0 && ok_x1, ok_y1 && ok_x0, ok_y1 && ok_x1};
    const int64_t dy[4] = {0, 0, 1, 1}, dx[4] = {0, 1, 0, 1};
    for (int64_t c = 0; c < channels; ++c) sample[c] = 0.f;
    for (int k = 0; k < 4; ++k) {
      if (!ok[k]) continue;
      const float* s = src + ((y0 + dy[k]) * src_w + (x0 + dx[k])) * channels;
      const float wk = w[k];
      for (int64_t c = 0; c < channels; ++c) sample[c] += wk * s[c];
    }
    float acc[kLanes] = {0.f};
    int64_t c = 0;
    for (; c + kLanes <= channels; c += kLanes) {
      for (int j = 0; j < kLanes; ++j) acc[j] += sample[c + j] * ref_px[j + c];
    }
    float total = 0.f;
    for (; c < channels; ++c) total += sample[c] * ref_px[c];
    for (int j = 0; j < kLanes; ++j) total += acc[j];
    out[i] = total / static_cast<float>(channels);
  }
}

}  // namespace

torch::Tensor GroupCorrelationFused(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& proj,
                                    const torch::Tensor& depth_samples) {
  THROW_CHECK(ref.device().is_cpu() && src.device().is_cpu()) << "the fused correlation runs on CPU only";
  THROW_CHECK(ref.scalar_type() == torch::kFloat32 && src.scalar_type() == torch::kFloat32)
      << "the fused correlation needs float32 features";
  THROW_CHECK_LE(ref.size(1), 1024) << "too many feature channels for the fused correlation";
  torch::NoGradGuard no_grad;
  const int64_t batch = ref.size(0), channels = ref.size(1), height = ref.size(2), width = ref.size(3);
  const int64_t src_h = src.size(2), src_w = src.size(3);
  const int64_t num_depth = depth_samples.size(1);
  // Channel-last copies: one pixel's channels are contiguous.
  const torch::Tensor ref_cl = ref.permute({0, 2, 3, 1}).contiguous();
  const torch::Tensor src_cl = src.permute({0, 2, 3, 1}).contiguous();
  const torch::Tensor depth = depth_samples.to(torch::kFloat32).contiguous();
  const torch::Tensor p = proj.to(torch::kFloat32).contiguous();
  torch::Tensor out = torch::empty({batch, num_depth, height, width}, ref.options().memory_format(torch::MemoryFormat::Contiguous));
  const float* ref_ptr = ref_cl.data_ptr<float>();
  const float* src_ptr = src_cl.data_ptr<float>();
  const float* depth_ptr = depth.data_ptr<float>();
  const float* p_ptr = p.data_ptr<float>();
  float* out_ptr = out.data_ptr<float>();
  // Same arithmetic as differentiable_warping, in float32: rot·[x, y, 1]·depth + t, Z ≤ 0.01 moved
  // to (w, h, 1), divide, normalise by (size − 1)/2; the kernel unnormalises like grid_sample.
  const float sx = static_cast<float>(static_cast<double>(src_w) / width);
  const float sy = static_cast<float>(static_cast<double>(src_h) / height);
  const float norm_x = static_cast<float>((src_w - 1) / 2.0), norm_y = static_cast<float>((src_h - 1) / 2.0);
  const float scale_x = static_cast<float>(src_w - 1) / 2, scale_y = static_cast<float>(src_h - 1) / 2;
  at::parallel_for(0, batch * num_depth * height, 1, [&](int64_t begin, int64_t end) {
    std::vector<float> gx(width), gy(width);
    for (int64_t row = begin; row < end; ++row) {
      const int64_t b = row / (num_depth * height);
      const int64_t d = (row / height) % num_depth;
      const int64_t y = row % height;
      const float* m = p_ptr + b * 16;
      const float* dep = depth_ptr + ((b * num_depth + d) * height + y) * width;
      const float yf = static_cast<float>(y) * sy;
      for (int64_t x = 0; x < width; ++x) {
        const float xf = static_cast<float>(x) * sx;
        const float z_depth = dep[x];
        float X = (m[0] * xf + m[1] * yf + m[2]) * z_depth + m[3];
        float Y = (m[4] * xf + m[5] * yf + m[6]) * z_depth + m[7];
        float Z = (m[8] * xf + m[9] * yf + m[10]) * z_depth + m[11];
        if (!(Z > 1e-2f)) {
          X = static_cast<float>(width);
          Y = static_cast<float>(height);
          Z = 1.f;
        }
        gx[x] = (X / Z) / norm_x - 1.f;
        gy[x] = (Y / Z) / norm_y - 1.f;
      }
      CorrelateRow(src_ptr + b * src_h * src_w * channels, ref_ptr + (b * height + y) * width * channels, channels,
                   src_h, src_w, gx.data(), gy.data(), width, scale_x, scale_y, out_ptr + row * width);
    }
  });
  return out.view({batch, 1, num_depth, height, width});
}

ConvReLUImpl::ConvReLUImpl(int64_t in, int64_t out) {
  conv = register_module("conv", nn::Conv2d(nn::Conv2dOptions(in, out, 3).padding(1).bias(false)));
}

torch::Tensor ConvReLUImpl::forward(const torch::Tensor& x) { return torch::relu(conv->forward(x)); }

PixelViewWeightImpl::PixelViewWeightImpl(int64_t groups) {
  conv = register_module("conv", nn::Sequential(ConvReLU(groups, 16), nn::Conv2d(nn::Conv2dOptions(16, 1, 1))));
}

torch::Tensor PixelViewWeightImpl::forward(const torch::Tensor& x) {
  THROW_CHECK_EQ(x.dim(), 5) << "PixelViewWeight expects (B,G,D,h,w)";
  const int64_t batch = x.size(0), groups = x.size(1), num_depth = x.size(2), height = x.size(3), width = x.size(4);
  torch::Tensor y = x.permute({0, 2, 1, 3, 4}).reshape({batch * num_depth, groups, height, width});
  y = conv->forward(y).reshape({batch, num_depth, height, width});
  y = torch::softmax(y, 1);
  return std::get<0>(torch::max(y, 1)).unsqueeze(1);
}

CorrBlock1DCostVolume::CorrBlock1DCostVolume(const torch::Tensor& init_corr, const torch::Tensor& corr, int64_t radius)
    : radius_(radius) {
  THROW_CHECK(corr.dim() == 5 && corr.size(1) == 1 && init_corr.sizes() == corr.sizes())
      << "CorrBlock1DCostVolume expects two (B,1,D,h,w) volumes, got " << init_corr.sizes() << " and " << corr.sizes();
  batch_ = corr.size(0);
  const int64_t d = corr.size(2);
  height_ = corr.size(3);
  width_ = corr.size(4);
  const int64_t n = batch_ * height_ * width_;
  // (B,1,D,h,w) → (B·h·w, D), then the level-1 average of pairs (avg_pool2d [1,2]).
  auto flat = [&](const torch::Tensor& v) { return v.permute({0, 3, 4, 1, 2}).reshape({n, d}).to(torch::kFloat32); };
  auto pool = [](const torch::Tensor& v) {
    return F::avg_pool1d(v.unsqueeze(1), F::AvgPool1dFuncOptions(2).stride(2)).squeeze(1);
  };
  corr_pyramid_.push_back(flat(corr).contiguous());
  init_corr_pyramid_.push_back(flat(init_corr).contiguous());
  corr_pyramid_.push_back(pool(corr_pyramid_[0]).contiguous());
  init_corr_pyramid_.push_back(pool(init_corr_pyramid_[0]).contiguous());
  offsets_ = torch::linspace(-radius, radius, 2 * radius + 1, corr.options().dtype(torch::kFloat32)).view({1, 2 * radius + 1});
}

torch::Tensor CorrBlock1DCostVolume::operator()(const torch::Tensor& disp) const {
  THROW_CHECK(disp.dim() == 4 && disp.size(0) == batch_ && disp.size(1) == 1 && disp.size(2) == height_ &&
              disp.size(3) == width_)
      << "lookup disp must be (B,1,h,w) matching the volume, got " << disp.sizes();
  const int64_t n = batch_ * height_ * width_;
  const torch::Tensor flat_disp = disp.detach().permute({0, 2, 3, 1}).reshape({n, 1}).to(torch::kFloat32);
  const bool needs_grad = torch::GradMode::is_enabled() &&
                          (corr_pyramid_[0].requires_grad() || init_corr_pyramid_[0].requires_grad());
  if (!needs_grad && flat_disp.device().is_cpu()) return LookupCpu(flat_disp.contiguous());
  std::vector<torch::Tensor> out;
  for (size_t i = 0; i < corr_pyramid_.size(); ++i) {
    const torch::Tensor positions = flat_disp / static_cast<double>(1 << i) + offsets_;
    out.push_back(core::LinearLookup1D(corr_pyramid_[i], positions));
    out.push_back(core::LinearLookup1D(init_corr_pyramid_[i], positions));
  }
  return torch::cat(out, 1).view({batch_, height_, width_, -1}).permute({0, 3, 1, 2});
}

torch::Tensor CorrBlock1DCostVolume::LookupCpu(const torch::Tensor& flat_disp) const {
  torch::NoGradGuard no_grad;
  const int64_t n = flat_disp.size(0), taps = 2 * radius_ + 1, levels = static_cast<int64_t>(corr_pyramid_.size());
  const int64_t channels = 2 * levels * taps;
  torch::Tensor out = torch::empty({n, channels}, flat_disp.options());
  std::vector<const float*> volumes;
  std::vector<int64_t> lengths;
  for (int64_t i = 0; i < levels; ++i) {
    // Order per level: Cg then C0 (see the class comment).
    volumes.push_back(corr_pyramid_[i].data_ptr<float>());
    volumes.push_back(init_corr_pyramid_[i].data_ptr<float>());
    lengths.push_back(corr_pyramid_[i].size(1));
  }
  const float* disp_ptr = flat_disp.data_ptr<float>();
  float* out_ptr = out.data_ptr<float>();
  const int64_t radius = radius_;
  at::parallel_for(0, n, 256, [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) {
      float* o = out_ptr + p * channels;
      for (int64_t i = 0; i < levels; ++i) {
        const int64_t length = lengths[i];
        const float centre = disp_ptr[p] / static_cast<float>(1 << i);
        for (int64_t v = 0; v < 2; ++v) {
          const float* row = volumes[2 * i + v] + p * length;
          for (int64_t k = -radius; k <= radius; ++k) {
            // Same arithmetic as LinearLookup1D: floor, weights, zeros outside [0, L−1].
            const float pos = centre + static_cast<float>(k);
            float value = 0.f;
            if (pos > -1.f && pos < static_cast<float>(length)) {
              const float p0 = std::floor(pos);
              const int64_t i0 = static_cast<int64_t>(p0);
              const float w1 = pos - p0, w0 = 1.f - w1;
              if (i0 >= 0) value += row[i0] * w0;
              if (i0 + 1 < length) value += row[i0 + 1] * w1;
            }
            *o++ = value;
          }
        }
      }
    }
  });
  return out.view({batch_, height_, width_, channels}).permute({0, 3, 1, 2});
}

}  // namespace igev::mvs
