#include "training/augment.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "io/base/check.h"

namespace igev::training {
namespace {

// PIL's Image.blend for uint8: out = in1 + alpha (in2 - in1), truncated toward zero by the C cast,
// then clipped (libImaging/Blend.c).
inline uint8_t Blend(double in1, double in2, double alpha) {
  const double v = in1 + alpha * (in2 - in1);
  const int iv = static_cast<int>(v);
  return static_cast<uint8_t>(std::clamp(iv, 0, 255));
}

inline int Luma(const cv::Vec3b& p) { return (19595 * p[0] + 38470 * p[1] + 7471 * p[2] + 0x8000) >> 16; }

void Brightness(cv::Mat& img, double f) {
  img.forEach<cv::Vec3b>([f](cv::Vec3b& p, const int*) {
    for (int c = 0; c < 3; ++c) p[c] = Blend(0.0, p[c], f);
  });
}

void Contrast(cv::Mat& img, double f) {
  double sum = 0;
  for (int y = 0; y < img.rows; ++y) {
    const cv::Vec3b* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < img.cols; ++x) sum += Luma(row[x]);
  }
  const double mean = static_cast<int>(sum / std::max<double>(1.0, img.total()) + 0.5);
  img.forEach<cv::Vec3b>([f, mean](cv::Vec3b& p, const int*) {
    for (int c = 0; c < 3; ++c) p[c] = Blend(mean, p[c], f);
  });
}

void Saturation(cv::Mat& img, double f) {
  img.forEach<cv::Vec3b>([f](cv::Vec3b& p, const int*) {
    const double g = Luma(p);
    for (int c = 0; c < 3; ++c) p[c] = Blend(g, p[c], f);
  });
}

void Hue(cv::Mat& img, double shift) {
  cv::Mat f, hsv;
  img.convertTo(f, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(f, hsv, cv::COLOR_RGB2HSV);  // H in degrees
  const float delta = static_cast<float>(shift * 360.0);
  hsv.forEach<cv::Vec3f>([delta](cv::Vec3f& p, const int*) {
    float h = std::fmod(p[0] + delta, 360.f);
    if (h < 0) h += 360.f;
    p[0] = h;
  });
  cv::cvtColor(hsv, f, cv::COLOR_HSV2RGB);
  f.convertTo(img, CV_8UC3, 255.0);
}

}  // namespace

ColorJitterDraw DrawColorJitter(const ColorJitterOptions& options, Rng& rng) {
  ColorJitterDraw draw;
  // torchvision: fn_idx = torch.randperm(4), then each factor is drawn (even when disabled the
  // order is drawn over all four).
  std::vector<int64_t> perm = rng.Permutation(4);
  const bool enabled[4] = {options.brightness > 0, options.contrast > 0,
                           options.saturation_min != 1 || options.saturation_max != 1, options.hue > 0};
  for (int64_t k : perm) {
    if (enabled[k]) draw.order.push_back(static_cast<int>(k));
  }
  if (enabled[0]) draw.brightness = rng.Uniform(std::max(0.0, 1 - options.brightness), 1 + options.brightness);
  if (enabled[1]) draw.contrast = rng.Uniform(std::max(0.0, 1 - options.contrast), 1 + options.contrast);
  if (enabled[2]) draw.saturation = rng.Uniform(options.saturation_min, options.saturation_max);
  if (enabled[3]) draw.hue = rng.Uniform(-options.hue, options.hue);
  return draw;
}

void ApplyColorJitter(const ColorJitterDraw& draw, cv::Mat& image) {
  THROW_CHECK_EQ(image.type(), CV_8UC3) << "ColorJitter needs an 8-bit RGB image";
  for (int k : draw.order) {
    switch (k) {
      case 0: Brightness(image, draw.brightness); break;
      case 1: Contrast(image, draw.contrast); break;
      case 2: Saturation(image, draw.saturation); break;
      case 3: Hue(image, draw.hue); break;
    }
  }
}

}  // namespace igev::training
