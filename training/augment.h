// Photometric and spatial augmentations of the authors' trainers, on 8-bit RGB cv::Mat (torch-free).
//
// ColorJitter follows torchvision.transforms.ColorJitter on PIL images (torchvision 0.14): each
// enabled factor is drawn uniformly from [max(0, 1 - x), 1 + x] (saturation from its given range,
// hue from [-h, h]) and the four adjustments are applied in a random order, each rounding back to
// uint8 as PIL does: brightness blends with black, contrast with the mean of the grey image
// (PIL "L": (19595 R + 38470 G + 7471 B + 2^15) >> 16, its mean rounded), saturation with the grey
// image, hue shifts H in HSV. Hue uses OpenCV's float HSV (PIL shifts its 8-bit H channel), so hue
// results differ from torchvision by a grey level or so.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "training/random.h"

namespace igev::training {

struct ColorJitterOptions {
  double brightness = 0;               // factor range [max(0, 1-b), 1+b]; 0 = off
  double contrast = 0;                 // likewise
  double saturation_min = 1, saturation_max = 1;  // factor range; [1, 1] = off
  double hue = 0;                      // shift in [-hue, hue] of a full turn (<= 0.5); 0 = off
};

// The random factors of one ColorJitter call, in application order.
struct ColorJitterDraw {
  std::vector<int> order;  // 0 brightness, 1 contrast, 2 saturation, 3 hue (enabled ones only)
  double brightness = 1, contrast = 1, saturation = 1, hue = 0;
};

ColorJitterDraw DrawColorJitter(const ColorJitterOptions& options, Rng& rng);
// Applies a draw to an 8-bit RGB image (in place). The contrast mean is that of `image` itself, so
// to jitter a stereo pair with one draw as the authors do (on the vertically stacked pair), pass
// the stacked image.
void ApplyColorJitter(const ColorJitterDraw& draw, cv::Mat& image);

// The MVS trainer's jitter (dtu_yao.py: ColorJitter(brightness=0.5, contrast=0.5)).
inline ColorJitterOptions MvsColorJitter() {
  ColorJitterOptions o;
  o.brightness = 0.5;
  o.contrast = 0.5;
  return o;
}

}  // namespace igev::training
