// Plain layers IGEV-MVS and IGEV-Stereo build the same way (the authors' igev_mvs.py and
// igev_stereo.py construct them inline, and update.py / extractor.py use the same plain Conv2d);
// kept apart from submodule.h so that only the network and module files include it.
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace igev::core {

// A plain nn.Conv2d(in, out, kernel, stride, padding, bias).
torch::nn::Conv2d PlainConv2d(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding,
                              bool bias = true);
// stem_2 / stem_4 / spx_4: [BasicConv_IN(in→out, 3×3, stride), Conv2d(out→out, 3×3, bias=False), IN, ReLU].
torch::nn::Sequential Stem(int64_t in, int64_t out, int64_t stride);
// spx and spx_gru: [ConvTranspose2d(2·32 → 9, 4×4, stride 2, padding 1)], the convex
// upsampling weights at full resolution.
torch::nn::Sequential SpxHead();

}  // namespace igev::core
