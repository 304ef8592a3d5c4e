#include "stereo/core/winograd_conv.h"

#include "stereo/core/fast_ops.h"

#include <ATen/autocast_mode.h>

#include <algorithm>
#include <cstdlib>
#include <new>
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

// The Winograd primitive for a band of an image: input (B,C,rows,W) -> O channels, zero padding
// pad_top/pad_bottom rows above/below it (1 at the image border, 0 where the band's input already
// holds the neighbouring rows) and 1 column left/right. The scratchpad is ours (user mode), so
// that every convolution shares one workspace. Throws dnnl::error when the kernel does not take the
// problem (or the CPU lacks AVX-512).
dnnl::convolution_forward::primitive_desc MakeWinograd(int64_t b, int64_t c, int64_t rows, int64_t w, int64_t o,
                                                       int64_t pad_top, int64_t pad_bottom) {
  const int64_t out_rows = rows + pad_top + pad_bottom - 2;
  const memory::desc src = ConvDesc(b, c, rows, w, tag::any);
  const memory::desc weights({o, c, 3, 3}, memory::data_type::f32, tag::any);
  const memory::desc dst = ConvDesc(b, o, out_rows, w, tag::any);
  const memory::desc bias({o}, memory::data_type::f32, tag::x);
  dnnl::primitive_attr attr;
  attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  return {{dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_winograd, src, weights, bias, dst,
           memory::dims{1, 1}, memory::dims{pad_top, 1}, memory::dims{pad_bottom, 1}},
          attr, Engine()};
}

// A strided view of a float32 CPU tensor (B,C,H,W) as oneDNN memory, without copying.
memory UserMemory(const torch::Tensor& t) {
  const auto s = t.strides();
  const memory::desc desc({t.size(0), t.size(1), t.size(2), t.size(3)}, memory::data_type::f32,
                          memory::dims{s[0], s[1], s[2], s[3]});
  return memory(desc, Engine(), t.data_ptr());
}

// One scratch area per thread for the blocked input, output and scratchpad of whichever band
// runs: the calls are sequential, so it needs the largest of them, not their sum (which LibTorch's
// allocator would keep cached, one block per size). Grown on demand, never shrunk.
class Workspace {
 public:
  ~Workspace() { std::free(data_); }
  void* Get(size_t bytes) {
    if (bytes > size_) {
      std::free(data_);
      size_ = (bytes + 4095) / 4096 * 4096;
      data_ = std::aligned_alloc(4096, size_);
      if (data_ == nullptr) throw std::bad_alloc();
    }
    return data_;
  }

 private:
  void* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace

// The convolution runs in bands of output rows. The Winograd kernel's scratchpad alone is about
// 7 KB per output pixel for 256 -> 384 channels, so a whole 1/4-resolution map of a 1600x1152 image
// would need 0.7 GB; bands of about kBandPixels pixels keep it and the blocked copies to ~50 MB
// (the lowest peak of the band sizes tried, at the same speed: docs/benchmarks.md).
constexpr int64_t kBandPixels = 4096;

// Output rows per band: a multiple of 4 (the kernel's output tile) of about kBandPixels pixels,
// preferring one that divides h. Equal bands matter for memory: the kernel may block the weights
// differently for a ragged last band, which then needs its own copy of the transformed weights.
int64_t BandRows(int64_t h, int64_t w) {
  const int64_t target = std::max<int64_t>(4, kBandPixels / std::max<int64_t>(w, 1) / 4 * 4);
  if (h <= target) return h;
  for (int64_t rows = target; rows >= std::max<int64_t>(4, target / 2); rows -= 4) {
    if (h % rows == 0) return rows;
  }
  return target;
}

struct Band {
  int64_t in_rows = 0, pad_top = 0, pad_bottom = 0;  // what the primitive was made for
  dnnl::convolution_forward::primitive_desc pd;
  dnnl::convolution_forward conv;
  int weights_index = 0;  // into Impl::weights (bands whose kernels block the weights alike share them)
};

struct WinogradConv3x3::Impl {
  // What the cached primitives and weights were built for.
  std::vector<int64_t> shape;                // B, C, H, W, O
  torch::Tensor weight_source, bias_source;  // held, so their storage cannot be reused under us
  int64_t weight_version = -1, bias_version = -1;

  int64_t band_rows = 0;            // output rows per band (the last band may have fewer)
  std::vector<Band> kinds;          // one per distinct (in_rows, pad_top, pad_bottom)
  std::vector<memory> weights;      // Winograd-domain weights (owned by oneDNN), per weights layout
  torch::Tensor padded_weights;     // (padded_out, C, 3, 3), kept for bands needing another layout
  torch::Tensor bias;               // zero-padded to padded_out
  int64_t padded_out = 0;           // O rounded up to the kernel's 16-channel blocks
  bool unsupported = false;         // the kernel refused a band of this problem: LibTorch for it

  // The band for output rows [r0, r1) of an image of h rows, made on first use.
  Band& KindFor(int64_t r0, int64_t r1, int64_t h, int64_t b, int64_t c, int64_t w) {
    const int64_t pad_top = r0 == 0 ? 1 : 0, pad_bottom = r1 == h ? 1 : 0;
    const int64_t in_rows = std::min(r1 + 1, h) - std::max<int64_t>(r0 - 1, 0);
    for (Band& k : kinds) {
      if (k.in_rows == in_rows && k.pad_top == pad_top && k.pad_bottom == pad_bottom) return k;
    }
    Band k;
    k.in_rows = in_rows;
    k.pad_top = pad_top;
    k.pad_bottom = pad_bottom;
    k.pd = MakeWinograd(b, c, in_rows, w, padded_out, pad_top, pad_bottom);
    k.conv = dnnl::convolution_forward(k.pd);
    k.weights_index = -1;
    for (size_t i = 0; i < weights.size(); ++i) {
      if (weights[i].get_desc() == k.pd.weights_desc()) k.weights_index = static_cast<int>(i);
    }
    if (k.weights_index < 0) {
      memory user(memory::desc({padded_out, c, 3, 3}, memory::data_type::f32, tag::oihw), Engine(),
                  padded_weights.data_ptr());
      memory transformed(k.pd.weights_desc(), Engine());
      dnnl::stream stream(Engine());
      dnnl::reorder(user, transformed).execute(stream, user, transformed);
      stream.wait();
      weights.push_back(transformed);
      k.weights_index = static_cast<int>(weights.size()) - 1;
    }
    kinds.push_back(std::move(k));
    return kinds.back();
  }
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
      MakeWinograd(1, 16, 8, 8, 16, 1, 1);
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
    s = Impl();
    s.padded_out = (o + 15) / 16 * 16;
    // Weights (O,C,3,3) zero-padded to padded_out output channels; the bands transform them.
    s.padded_weights = torch::zeros({s.padded_out, c, 3, 3}, weight.options());
    s.padded_weights.narrow(0, 0, o).copy_(weight);
    s.bias = torch::zeros({s.padded_out}, weight.options());
    if (bias.defined()) s.bias.narrow(0, 0, o).copy_(bias);
    s.band_rows = BandRows(h, w);
    s.shape = shape;
    s.weight_source = weight;
    s.weight_version = TensorVersion(weight);
    s.bias_source = bias;
    s.bias_version = bias.defined() ? TensorVersion(bias) : -1;
  }
  if (s.unsupported) return reference();

  // Per band: reorder the input rows (with their 1-row halo) into oneDNN's blocked layout in the
  // workspace, convolve, and reorder the result into its rows of a channels-last tensor.
  torch::Tensor out = torch::empty({b, s.padded_out, h, w}, x.options().memory_format(torch::MemoryFormat::ChannelsLast));
  dnnl::stream stream(Engine());
  thread_local Workspace workspace;
  memory bias_memory(memory::desc({s.padded_out}, memory::data_type::f32, tag::x), Engine(), s.bias.data_ptr());
  const auto round_up = [](size_t n) { return (n + 4095) / 4096 * 4096; };
  for (int64_t r0 = 0; r0 < h; r0 += s.band_rows) {
    const int64_t r1 = std::min(h, r0 + s.band_rows);
    Band* kind = nullptr;
    try {
      kind = &s.KindFor(r0, r1, h, b, c, w);
    } catch (const dnnl::error&) {
      s.unsupported = true;  // remembered until the shape or the weights change
      return reference();
    }
    const size_t src_bytes = round_up(kind->pd.src_desc().get_size());
    const size_t dst_bytes = round_up(kind->pd.dst_desc().get_size());
    char* area = static_cast<char*>(workspace.Get(src_bytes + dst_bytes + kind->pd.scratchpad_desc().get_size()));
    memory src(kind->pd.src_desc(), Engine(), area);
    memory dst(kind->pd.dst_desc(), Engine(), area + src_bytes);
    memory scratchpad(kind->pd.scratchpad_desc(), Engine(), area + src_bytes + dst_bytes);
    const int64_t in_r0 = std::max<int64_t>(r0 - 1, 0);
    memory user_src = UserMemory(x.narrow(2, in_r0, kind->in_rows));
    dnnl::reorder(user_src, src).execute(stream, user_src, src);
    kind->conv.execute(stream, {{DNNL_ARG_SRC, src},
                                {DNNL_ARG_WEIGHTS, s.weights[kind->weights_index]},
                                {DNNL_ARG_BIAS, bias_memory},
                                {DNNL_ARG_DST, dst},
                                {DNNL_ARG_SCRATCHPAD, scratchpad}});
    memory user_dst = UserMemory(out.narrow(2, r0, r1 - r0));
    dnnl::reorder(dst, user_dst).execute(stream, dst, user_dst);
  }
  stream.wait();
  last_used_winograd_ = true;
  return s.padded_out == o ? out : out.narrow(1, 0, o);
#else
  (void)enabled;
  return reference();
#endif
}

}  // namespace igev::core
