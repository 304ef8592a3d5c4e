#include "stereo/core/heads.h"

#include "stereo/core/submodule.h"

namespace igev::core {
namespace nn = torch::nn;

nn::Conv2d PlainConv2d(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding, bool bias) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(bias));
}

nn::Sequential Stem(int64_t in, int64_t out, int64_t stride) {
  return nn::Sequential(BasicConvIN(ConvOpts(in, out, 3, stride, 1)), PlainConv2d(out, out, 3, 1, 1, false),
                        InstanceNorm(), nn::ReLU());
}

nn::Sequential SpxHead() {
  return nn::Sequential(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(2 * 32, 9, 4).stride(2).padding(1)));
}

}  // namespace igev::core
