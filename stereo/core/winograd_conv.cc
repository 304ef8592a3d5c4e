#include "stereo/core/winograd_conv.h"

#include "stereo/core/fast_ops.h"

#include <ATen/autocast_mode.h>

#include <cstdlib>
#include <vector>

#ifdef IGEV_HAVE_ONEDNN
#include <oneapi/dnnl/dnnl.hpp>
#endif

namespace igev::core {

#ifdef IGEV_HAVE_ONEDNN
namespace {
using dnnl::memory;
using tag = memory::format_tag;

dnnl::engine& Engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

memory::desc ConvDesc(int64_t b, int64_t c, int64_t h, int64_t w, memory::format_tag t) {
  return memory::desc({b, c, h, w}, memory::data_type::f32, t);
}

// The Winograd primitive for (B,C,H,W) -> O channels, or throws dnnl::error when the kernel does
// not take the problem (or the CPU lacks AVX-512).
dnnl::convolution_forward::primitive_desc MakeWinograd(int64_t b, int64_t c, int64_t h, int64_t w, int64_t o,
                                                       bool with_bias) {
  const memory::desc src = ConvDesc(b, c, h, w, tag::any);
  const memory::desc weights({o, c, 3, 3}, memory::data_type::f32, tag::any);
  const memory::desc dst = ConvDesc(b, o, h, w, tag::any);
  const memory::desc bias({o}, memory::data_type::f32, tag::x);
  const memory::dims stride = {1, 1}, pad = {1, 1};
  if (with_bias) {
    return {{dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_winograd, src, weights, bias, dst,
             stride, pad, pad},
            Engine()};
  }
  return {{dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_winograd, src, weights, dst, stride,
           pad, pad},
          Engine()};
}

// A strided view of a float32 CPU tensor (B,C,H,W) as oneDNN memory, without copying.
memory UserMemory(const torch::Tensor& t) {
  const auto s = t.strides();
  const memory::desc desc({t.size(0), t.size(1), t.size(2), t.size(3)}, memory::data_type::f32,
                          memory::dims{s[0], s[1], s[2], s[3]});
  return memory(desc, Engine(), t.data_ptr());
}

}  // namespace

struct WinogradConv3x3::Impl {
  // What the cached primitive and weights were built for.
  std::vector<int64_t> shape;             // B, C, H, W, O
  torch::Tensor weight_source, bias_source;  // held, so their storage cannot be reused under us
  int64_t weight_version = -1, bias_version = -1;

  dnnl::convolution_forward::primitive_desc pd;
  dnnl::convolution_forward conv;
  memory weights;           // Winograd-domain weights (owned by oneDNN)
  torch::Tensor bias;       // zero-padded to padded_out
  int64_t padded_out = 0;   // O rounded up to the kernel's 16-channel blocks
};
#else
struct WinogradConv3x3::Impl {};
#endif

bool WinogradAvailable() {
#ifdef IGEV_HAVE_ONEDNN
  static const bool available = [] {
    const char* off = std::getenv("IGEV_NO_WINOGRAD");
    if (off != nullptr && off[0] != '\0' && off[0] != '0') return false;
    try {
      MakeWinograd(1, 16, 8, 8, 16, true);
      return true;
    } catch (const dnnl::error&) {
      return false;
    }
  }();
  return available;
#else
  return false;
#endif
}

WinogradConv3x3::WinogradConv3x3() : impl_(std::make_unique<Impl>()) {}
WinogradConv3x3::~WinogradConv3x3() = default;
WinogradConv3x3::WinogradConv3x3(WinogradConv3x3&&) noexcept = default;
WinogradConv3x3& WinogradConv3x3::operator=(WinogradConv3x3&&) noexcept = default;

torch::Tensor WinogradConv3x3::Forward(const torch::Tensor& x, const torch::Tensor& weight,
                                       const torch::Tensor& bias, bool enabled) {
  last_used_winograd_ = false;
  const auto reference = [&] {
    return torch::conv2d(x, weight, bias.defined() ? c10::optional<torch::Tensor>(bias) : c10::nullopt, 1, 1);
  };
#ifdef IGEV_HAVE_ONEDNN
  const bool needs_grad = torch::GradMode::is_enabled() &&
                          (x.requires_grad() || weight.requires_grad() || (bias.defined() && bias.requires_grad()));
  const bool applies = enabled && !needs_grad && !at::autocast::is_cpu_enabled() && x.device().is_cpu() &&
                       weight.device().is_cpu() && x.scalar_type() == torch::kFloat &&
                       weight.scalar_type() == torch::kFloat && (!bias.defined() || bias.scalar_type() == torch::kFloat) &&
                       x.dim() == 4 && weight.dim() == 4 && weight.size(1) == x.size(1) && weight.size(2) == 3 &&
                       weight.size(3) == 3 && x.size(1) % 16 == 0 && x.numel() > 0 && WinogradAvailable();
  if (!applies) return reference();

  Impl& s = *impl_;
  const int64_t b = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3), o = weight.size(0);
  const std::vector<int64_t> shape = {b, c, h, w, o};
  const bool same_weights = s.weight_source.defined() && s.weight_source.is_same(weight) &&
                            s.weight_version == TensorVersion(weight) &&
                            s.bias_source.defined() == bias.defined() &&
                            (!bias.defined() || (s.bias_source.is_same(bias) && s.bias_version == TensorVersion(bias)));
  if (shape != s.shape || !same_weights) {
    torch::NoGradGuard no_grad;
    const int64_t padded_out = (o + 15) / 16 * 16;
    try {
      s.pd = MakeWinograd(b, c, h, w, padded_out, /*with_bias=*/true);
    } catch (const dnnl::error&) {
      s.shape.clear();
      return reference();
    }
    s.conv = dnnl::convolution_forward(s.pd);
    // Weights (O,C,3,3) zero-padded to padded_out output channels, then into the Winograd domain.
    torch::Tensor w_padded = torch::zeros({padded_out, c, 3, 3}, weight.options());
    w_padded.narrow(0, 0, o).copy_(weight);
    s.weights = memory(s.pd.weights_desc(), Engine());
    dnnl::stream stream(Engine());
    memory user_weights(memory::desc({padded_out, c, 3, 3}, memory::data_type::f32, tag::oihw), Engine(),
                        w_padded.data_ptr());
    dnnl::reorder(user_weights, s.weights).execute(stream, user_weights, s.weights);
    stream.wait();
    s.bias = torch::zeros({padded_out}, weight.options());
    if (bias.defined()) s.bias.narrow(0, 0, o).copy_(bias);
    s.padded_out = padded_out;
    s.shape = shape;
    s.weight_source = weight;
    s.weight_version = TensorVersion(weight);
    s.bias_source = bias;
    s.bias_version = bias.defined() ? TensorVersion(bias) : -1;
  }

  // The kernel works on oneDNN's blocked layout (nChw16c): the input is reordered into a scratch
  // buffer from LibTorch's allocator, and the result back into a channels-last tensor.
  dnnl::stream stream(Engine());
  const auto scratch = [&](const memory::desc& desc) {
    return torch::empty({static_cast<int64_t>(desc.get_size())}, x.options().dtype(torch::kByte));
  };
  const torch::Tensor src_buffer = scratch(s.pd.src_desc());
  const torch::Tensor dst_buffer = scratch(s.pd.dst_desc());
  memory src(s.pd.src_desc(), Engine(), src_buffer.data_ptr());
  memory dst(s.pd.dst_desc(), Engine(), dst_buffer.data_ptr());
  memory user_src = UserMemory(x);
  dnnl::reorder(user_src, src).execute(stream, user_src, src);
  memory bias_memory(memory::desc({s.padded_out}, memory::data_type::f32, tag::x), Engine(), s.bias.data_ptr());
  s.conv.execute(stream, {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, s.weights}, {DNNL_ARG_BIAS, bias_memory},
                          {DNNL_ARG_DST, dst}});
  torch::Tensor out = torch::empty({b, s.padded_out, h, w}, x.options().memory_format(torch::MemoryFormat::ChannelsLast));
  memory user_dst = UserMemory(out);
  dnnl::reorder(dst, user_dst).execute(stream, dst, user_dst);
  stream.wait();
  last_used_winograd_ = true;
  return s.padded_out == o ? out : out.narrow(1, 0, o);
#else
  (void)enabled;
  return reference();
#endif
}

}  // namespace igev::core
