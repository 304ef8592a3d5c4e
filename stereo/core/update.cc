#include "stereo/core/update.h"

#include "io/base/check.h"
#include "stereo/core/fast_ops.h"
#include "stereo/core/heads.h"
#include "stereo/core/sampling.h"
#include "stereo/core/submodule.h"

namespace igev::core {
namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace {
torch::Tensor Relu_(torch::Tensor x) { return InPlaceAllowed() ? torch::relu_(x) : torch::relu(x); }
torch::Tensor Cat(const std::vector<torch::Tensor>& x) { return x.size() == 1 ? x[0] : torch::cat(x, 1); }
}  // namespace

ConvGRUImpl::ConvGRUImpl(int64_t hidden_dim, int64_t input_dim, int64_t kernel_size)
    : hidden_dim_(hidden_dim), padding_(kernel_size / 2) {
  convz = register_module("convz", PlainConv2d(hidden_dim + input_dim, hidden_dim, kernel_size, 1, padding_));
  convr = register_module("convr", PlainConv2d(hidden_dim + input_dim, hidden_dim, kernel_size, 1, padding_));
  convq = register_module("convq", PlainConv2d(hidden_dim + input_dim, hidden_dim, kernel_size, 1, padding_));
}

torch::Tensor ConvGRUImpl::forward(const torch::Tensor& h, const GruContext& c, const std::vector<torch::Tensor>& x_list) {
  const torch::Tensor x = Cat(x_list);
  const torch::Tensor hx = torch::cat({h, x}, 1);
  torch::Tensor z = convz->forward(hx);
  torch::Tensor r = convr->forward(hx);
  if (c.defined()) {
    z = z + c.cz;
    r = r + c.cr;
  }
  z = torch::sigmoid(z);
  r = torch::sigmoid(r);
  torch::Tensor q = convq->forward(torch::cat({r * h, x}, 1));
  if (c.defined()) q = q + c.cq;
  q = torch::tanh(q);
  return (1 - z) * h + z * q;
}

void ConvGRUImpl::RefreshFusedWeights() {
  const std::vector<torch::Tensor> params = {convz->weight, convr->weight, convq->weight,
                                             convz->bias,   convr->bias,   convq->bias};
  std::vector<int64_t> versions;
  for (const torch::Tensor& p : params) {
    versions.push_back(TensorVersion(p));
    versions.push_back(reinterpret_cast<int64_t>(p.data_ptr()));
  }
  if (w_x_.defined() && versions == weight_versions_ && w_x_.device() == params[0].device() &&
      w_x_.scalar_type() == params[0].scalar_type()) {
    return;
  }
  torch::NoGradGuard no_grad;
  const int64_t hd = hidden_dim_;
  const int64_t in = convz->weight.size(1) - hd;
  auto h_part = [&](const torch::Tensor& w) { return w.narrow(1, 0, hd); };
  auto x_part = [&](const torch::Tensor& w) { return w.narrow(1, hd, in); };
  const auto mf = torch::MemoryFormat::ChannelsLast;
  w_x_ = torch::cat({x_part(convz->weight), x_part(convr->weight), x_part(convq->weight)}, 0).contiguous(mf);
  b_x_ = torch::cat({convz->bias, convr->bias, convq->bias}, 0).contiguous();
  w_hzr_ = torch::cat({h_part(convz->weight), h_part(convr->weight)}, 0).contiguous(mf);
  w_hq_ = h_part(convq->weight).contiguous(mf);
  weight_versions_ = versions;
}

torch::Tensor ConvGRUImpl::ForwardFused(const torch::Tensor& h, const GruContext& c,
                                        const std::vector<torch::Tensor>& x_list, bool winograd) {
  RefreshFusedWeights();
  const int64_t hd = hidden_dim_;
  const auto conv = [&](WinogradConv3x3& site, const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
    if (winograd && padding_ == 1) return site.Forward(x, w, b);
    return F::conv2d(x, w, F::Conv2dFuncOptions().bias(b).padding(padding_));
  };
  // (B, 3·hd, H, W): z | r | q parts of x, and (B, 2·hd, H, W): z | r parts of h.
  const torch::Tensor xc = conv(wino_x_, x_list.size() == 1 ? x_list[0] : CatChannels(x_list), w_x_, b_x_);
  const torch::Tensor hc = conv(wino_hzr_, h, w_hzr_, {});
  torch::Tensor z = xc.narrow(1, 0, hd) + hc.narrow(1, 0, hd);
  torch::Tensor r = xc.narrow(1, hd, hd) + hc.narrow(1, hd, hd);
  if (c.defined()) {
    z.add_(c.cz);
    r.add_(c.cr);
  }
  z.sigmoid_();
  r.sigmoid_();
  torch::Tensor q = conv(wino_hq_, r.mul_(h), w_hq_, {}).add_(xc.narrow(1, 2 * hd, hd));
  if (c.defined()) q.add_(c.cq);
  q.tanh_();
  // (1 − z)·h + z·q = h + z·(q − h)
  return q.sub_(h).mul_(z).add_(h);
}

BasicMotionEncoderImpl::BasicMotionEncoderImpl(int64_t cor_planes) {
  convc1 = register_module("convc1", PlainConv2d(cor_planes, 64, 1, 1, 0));
  convc2 = register_module("convc2", PlainConv2d(64, 64, 3, 1, 1));
  convd1 = register_module("convd1", PlainConv2d(1, 64, 7, 1, 3));
  convd2 = register_module("convd2", PlainConv2d(64, 64, 3, 1, 1));
  conv = register_module("conv", PlainConv2d(64 + 64, 128 - 1, 3, 1, 1));
}

torch::Tensor BasicMotionEncoderImpl::forward(const torch::Tensor& disp, const torch::Tensor& corr) {
  torch::Tensor cor = Relu_(convc1->forward(corr));
  cor = Relu_(convc2->forward(cor));
  torch::Tensor disp_ = Relu_(convd1->forward(disp));
  disp_ = Relu_(convd2->forward(disp_));
  torch::Tensor out = Relu_(conv->forward(torch::cat({cor, disp_}, 1)));
  return torch::cat({out, disp}, 1);
}

torch::Tensor BasicMotionEncoderImpl::ForwardFeatures(const torch::Tensor& disp, const torch::Tensor& corr,
                                                      bool winograd) {
  torch::Tensor cor = convc1->forward(corr).relu_();
  cor = wino_c2_.Forward(cor, convc2->weight, convc2->bias, winograd).relu_();
  torch::Tensor disp_ = convd1->forward(disp).relu_();
  disp_ = wino_d2_.Forward(disp_, convd2->weight, convd2->bias, winograd).relu_();
  return wino_conv_.Forward(CatChannels({cor, disp_}), conv->weight, conv->bias, winograd).relu_();
}

DispHeadImpl::DispHeadImpl(int64_t input_dim, int64_t hidden_dim, int64_t output_dim) {
  conv1 = register_module("conv1", PlainConv2d(input_dim, hidden_dim, 3, 1, 1));
  conv2 = register_module("conv2", PlainConv2d(hidden_dim, output_dim, 3, 1, 1));
}

torch::Tensor DispHeadImpl::forward(const torch::Tensor& x) { return conv2->forward(Relu_(conv1->forward(x))); }

torch::Tensor DispHeadImpl::ForwardWinograd(const torch::Tensor& x) {
  return conv2->forward(Relu_(wino_conv1_.Forward(x, conv1->weight, conv1->bias)));
}

BasicMultiUpdateBlockImpl::BasicMultiUpdateBlockImpl(const UpdateBlockOptions& options) : options_(options) {
  THROW_CHECK(options.n_gru_layers >= 1 && options.n_gru_layers <= 3) << "n_gru_layers must be 1..3";
  const auto& hd = options.hidden_dims;
  const int64_t encoder_output_dim = 128;
  const int n = options.n_gru_layers;
  encoder = register_module("encoder", BasicMotionEncoder(options.cor_planes));
  gru04 = register_module("gru04", ConvGRU(hd[2], encoder_output_dim + hd[1] * (n > 1)));
  gru08 = register_module("gru08", ConvGRU(hd[1], hd[0] * (n == 3) + hd[2]));
  gru16 = register_module("gru16", ConvGRU(hd[0], hd[1]));
  disp_head = register_module("disp_head", DispHead(hd[2], 256, 1));
  mask_feat_4 = register_module("mask_feat_4", nn::Sequential(PlainConv2d(hd[2], 32, 3, 1, 1), nn::ReLU()));
}

torch::Tensor BasicMultiUpdateBlockImpl::Gru(ConvGRU& gru, const torch::Tensor& h, const GruContext& c,
                                             const std::vector<torch::Tensor>& x) {
  if (options_.fused_gru && InPlaceAllowed()) return gru->ForwardFused(h, c, x);
  return gru->forward(h, c, x);
}

bool BasicMultiUpdateBlockImpl::FastPath() const { return options_.fused_gru && InPlaceAllowed(); }

std::vector<torch::Tensor> BasicMultiUpdateBlockImpl::UpdateHidden(std::vector<torch::Tensor> net,
                                                                   const std::vector<GruContext>& context,
                                                                   const torch::Tensor& corr, const torch::Tensor& disp,
                                                                   torch::Tensor* motion_out) {
  const int n = options_.n_gru_layers;
  if (!FastPath()) {
    if (motion_out != nullptr) *motion_out = encoder->forward(disp, corr);
    return forward(std::move(net), context, corr, disp, true, true, true, /*update=*/false).net;
  }
  THROW_CHECK_GE(static_cast<int>(net.size()), n) << "update block needs one hidden state per GRU level";
  THROW_CHECK(context.empty() || static_cast<int>(context.size()) >= n) << "context must be empty or one per level";
  // forward() step by step, in the same order of operations.
  const bool wino = options_.winograd;
  const GruContext none;
  auto ctx = [&](int i) -> const GruContext& { return context.empty() ? none : context[i]; };
  if (n == 3) net[2] = gru16->ForwardFused(net[2], ctx(2), {Pool2x(net[1])}, wino);
  if (n >= 2) {
    if (n > 2) {
      net[1] = gru08->ForwardFused(net[1], ctx(1), {CatChannels({Pool2x(net[0]), Interp(net[2], net[1])})}, wino);
    } else {
      net[1] = gru08->ForwardFused(net[1], ctx(1), {Pool2x(net[0])}, wino);
    }
  }
  // BasicMotionEncoder: [relu(conv(cat(cor, disp_feat))) (127), disp] (128), then the 1/8 state.
  const torch::Tensor features = encoder->ForwardFeatures(disp, corr, wino);
  const torch::Tensor x =
      n > 1 ? CatChannels({features, disp, Interp(net[1], net[0])}) : CatChannels({features, disp});
  if (motion_out != nullptr) *motion_out = x.narrow(1, 0, features.size(1) + 1);
  net[0] = gru04->ForwardFused(net[0], ctx(0), {x}, wino);
  return net;
}

torch::Tensor BasicMultiUpdateBlockImpl::DeltaDisp(const torch::Tensor& net04) {
  return FastPath() && options_.winograd ? disp_head->ForwardWinograd(net04) : disp_head->forward(net04);
}

torch::Tensor BasicMultiUpdateBlockImpl::MaskFeatures(const torch::Tensor& net04) {
  if (!FastPath() || !options_.winograd) return mask_feat_4->forward(net04);
  const auto* conv = mask_feat_4->ptr(0)->as<nn::Conv2dImpl>();
  return wino_mask_.Forward(net04, conv->weight, conv->bias).relu_();
}

UpdateBlockOutput BasicMultiUpdateBlockImpl::forward(std::vector<torch::Tensor> net,
                                                     const std::vector<GruContext>& context,
                                                     const torch::Tensor& corr, const torch::Tensor& disp,
                                                     bool iter04, bool iter08, bool iter16, bool update) {
  const int n = options_.n_gru_layers;
  THROW_CHECK_GE(static_cast<int>(net.size()), n) << "update block needs one hidden state per GRU level";
  THROW_CHECK(context.empty() || static_cast<int>(context.size()) >= n) << "context must be empty or one per level";
  const GruContext none;
  auto ctx = [&](int i) -> const GruContext& { return context.empty() ? none : context[i]; };
  if (iter16 && n == 3) net[2] = Gru(gru16, net[2], ctx(2), {Pool2x(net[1])});
  if (iter08 && n >= 2) {
    if (n > 2) {
      net[1] = Gru(gru08, net[1], ctx(1), {Pool2x(net[0]), Interp(net[2], net[1])});
    } else {
      net[1] = Gru(gru08, net[1], ctx(1), {Pool2x(net[0])});
    }
  }
  if (iter04) {
    const torch::Tensor motion_features = encoder->forward(disp, corr);
    if (n > 1) {
      net[0] = Gru(gru04, net[0], ctx(0), {motion_features, Interp(net[1], net[0])});
    } else {
      net[0] = Gru(gru04, net[0], ctx(0), {motion_features});
    }
  }
  UpdateBlockOutput out;
  if (update) {
    out.delta_disp = disp_head->forward(net[0]);
    out.mask_feat_4 = mask_feat_4->forward(net[0]);
  }
  out.net = std::move(net);
  return out;
}

}  // namespace igev::core
