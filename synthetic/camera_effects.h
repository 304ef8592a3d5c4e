// What a real camera does to the rendered radiance: exposure, a gamma tone curve, optical blur,
// sensor noise, 8-bit quantisation and JPEG compression. Each image's settings are drawn from ranges,
// so the networks meet the artefacts of real photographs.
#pragma once

#include <opencv2/core.hpp>

#include "synthetic/random.h"

namespace igev::synthetic {

struct CameraEffectsOptions {
  double exposure_stops = 0.35;  // exposure multiplied by 2^U(-stops, stops)
  double min_gamma = 1.9;        // tone curve v = (exposure * radiance)^(1 / gamma), gamma ~ U(min, max)
  double max_gamma = 2.5;
  double blur_probability = 0.5;  // chance of a Gaussian optical blur ...
  double max_blur_sigma = 0.9;    // ... with sigma ~ U(0.2, max) pixels
  double max_noise_sigma = 3.5;   // noise sigma ~ U(0.3, max) in 8-bit units at full brightness
  double jpeg_probability = 0.7;  // chance of a JPEG round trip ...
  int min_jpeg_quality = 70;      // ... with quality ~ U{min..max}
  int max_jpeg_quality = 95;

  bool Check() const;
  // No effects at all: exposure 1, gamma 2.2 only (for ground-truth checks).
  static CameraEffectsOptions None();
};

// The settings of one image.
struct CameraEffects {
  double exposure = 1;     // multiplier on top of the lighting's nominal exposure
  double gamma = 2.2;
  double blur_sigma = 0;   // pixels; 0 = none
  double noise_sigma = 0;  // 8-bit units; 0 = none
  int jpeg_quality = 0;    // 0 = no JPEG round trip

  static CameraEffects Draw(const CameraEffectsOptions& options, Rng& rng);
};

// Linear radiance (CV_32FC3) times `base_exposure` -> 8-bit RGB (CV_8UC3) through `effects`. Noise is
// signal dependent (sigma * sqrt(0.2 + 0.8 v)) and drawn from `rng` row by row (deterministic).
cv::Mat ApplyCameraEffects(const cv::Mat& radiance, float base_exposure, const CameraEffects& effects, Rng& rng);

}  // namespace igev::synthetic
