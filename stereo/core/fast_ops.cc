#include "stereo/core/fast_ops.h"

#include "io/base/check.h"

namespace igev::core {
namespace F = torch::nn::functional;

int64_t TensorVersion(const torch::Tensor& t) { return t.is_inference() ? 0 : static_cast<int64_t>(t._version()); }

torch::Tensor CatChannels(const std::vector<torch::Tensor>& parts) {
  THROW_CHECK(!parts.empty()) << "CatChannels: nothing to concatenate";
  const torch::Tensor& first = parts[0];
  THROW_CHECK_EQ(first.dim(), 4) << "CatChannels expects (B,C,H,W) maps";
  int64_t channels = 0;
  for (const torch::Tensor& p : parts) {
    THROW_CHECK(p.dim() == 4 && p.size(0) == first.size(0) && p.size(2) == first.size(2) && p.size(3) == first.size(3))
        << "CatChannels: shapes differ, " << first.sizes() << " and " << p.sizes();
    channels += p.size(1);
  }
  if (parts.size() == 1) return first;
  const auto format = first.size(1) > 1 ? first.suggest_memory_format() : parts.back().suggest_memory_format();
  torch::Tensor out = torch::empty({first.size(0), channels, first.size(2), first.size(3)},
                                   first.options().memory_format(format));
  int64_t offset = 0;
  for (const torch::Tensor& p : parts) {
    out.narrow(1, offset, p.size(1)).copy_(p);
    offset += p.size(1);
  }
  return out;
}

void FoldedConvBatchNorm::Refresh(const torch::nn::Conv2d& conv, const torch::nn::BatchNorm2d& bn,
                                  const torch::Tensor& x) {
  std::vector<torch::Tensor> tensors = {conv->weight, bn->weight, bn->bias, bn->running_mean, bn->running_var};
  if (conv->bias.defined()) tensors.push_back(conv->bias);
  std::vector<int64_t> key;
  for (const torch::Tensor& t : tensors) {
    key.push_back(TensorVersion(t));
    key.push_back(reinterpret_cast<int64_t>(t.data_ptr()));
  }
  key.push_back(static_cast<int64_t>(x.suggest_memory_format()));
  if (weight_.defined() && key == key_) return;
  torch::NoGradGuard no_grad;
  const double eps = bn->options.eps();
  const torch::Tensor scale = bn->weight.to(torch::kFloat64) / (bn->running_var.to(torch::kFloat64) + eps).sqrt();
  const torch::Tensor conv_bias =
      conv->bias.defined() ? conv->bias.to(torch::kFloat64) : torch::zeros_like(scale);
  const auto dtype = conv->weight.scalar_type();
  weight_ = (conv->weight.to(torch::kFloat64) * scale.view({-1, 1, 1, 1})).to(dtype).contiguous(x.suggest_memory_format());
  bias_ = ((conv_bias - bn->running_mean.to(torch::kFloat64)) * scale + bn->bias.to(torch::kFloat64)).to(dtype);
  key_ = std::move(key);
}

torch::Tensor FoldedConvBatchNorm::Forward(const torch::Tensor& x, const torch::nn::Conv2d& conv,
                                           const torch::nn::BatchNorm2d& bn) {
  Refresh(conv, bn, x);
  const auto& o = conv->options;
  THROW_CHECK(c10::holds_alternative<torch::ExpandingArray<2>>(o.padding()))
      << "FoldedConvBatchNorm supports explicit integer padding only";
  return F::conv2d(x, weight_,
                   F::Conv2dFuncOptions()
                       .bias(bias_)
                       .stride(o.stride())
                       .padding(c10::get<torch::ExpandingArray<2>>(o.padding()))
                       .dilation(o.dilation())
                       .groups(o.groups()));
}

}  // namespace igev::core
