#include "synthetic/camera_effects.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"

namespace igev::synthetic {

bool CameraEffectsOptions::Check() const {
  return exposure_stops >= 0 && min_gamma > 0 && min_gamma <= max_gamma && blur_probability >= 0 &&
         blur_probability <= 1 && max_blur_sigma >= 0 && max_noise_sigma >= 0 && jpeg_probability >= 0 &&
         jpeg_probability <= 1 && min_jpeg_quality >= 1 && min_jpeg_quality <= max_jpeg_quality &&
         max_jpeg_quality <= 100;
}

CameraEffectsOptions CameraEffectsOptions::None() {
  CameraEffectsOptions options;
  options.exposure_stops = 0;
  options.min_gamma = options.max_gamma = 2.2;
  options.blur_probability = 0;
  options.max_blur_sigma = 0;
  options.max_noise_sigma = 0;
  options.jpeg_probability = 0;
  return options;
}

CameraEffects CameraEffects::Draw(const CameraEffectsOptions& options, Rng& rng) {
  THROW_CHECK(options.Check()) << "invalid CameraEffectsOptions";
  CameraEffects effects;
  // Every number is drawn whether used or not, so options never shift the stream.
  const double exposure_u = rng.Uniform(-1, 1);
  const double gamma_u = rng.Uniform();
  const bool blur = rng.Bernoulli(options.blur_probability);
  const double blur_u = rng.Uniform();
  const double noise_u = rng.Uniform();
  const bool jpeg = rng.Bernoulli(options.jpeg_probability);
  const int quality = rng.UniformInt(options.min_jpeg_quality, options.max_jpeg_quality);
  effects.exposure = std::pow(2.0, options.exposure_stops * exposure_u);
  effects.gamma = options.min_gamma + (options.max_gamma - options.min_gamma) * gamma_u;
  effects.blur_sigma = blur && options.max_blur_sigma > 0.2 ? 0.2 + (options.max_blur_sigma - 0.2) * blur_u : 0;
  effects.noise_sigma = options.max_noise_sigma > 0.3 ? 0.3 + (options.max_noise_sigma - 0.3) * noise_u : 0;
  effects.jpeg_quality = jpeg ? quality : 0;
  return effects;
}

cv::Mat ApplyCameraEffects(const cv::Mat& radiance, float base_exposure, const CameraEffects& effects, Rng& rng) {
  THROW_CHECK_EQ(radiance.type(), CV_32FC3);
  cv::Mat linear = radiance * (base_exposure * effects.exposure);
  if (effects.blur_sigma > 0) cv::GaussianBlur(linear, linear, cv::Size(0, 0), effects.blur_sigma);
  const float inv_gamma = static_cast<float>(1.0 / effects.gamma);
  const float sigma = static_cast<float>(effects.noise_sigma);
  cv::Mat out(radiance.size(), CV_8UC3);
  // One generator per row, forked from a single draw: the same numbers whatever the threading.
  const Rng noise_rng(rng.Next());
  cv::parallel_for_(cv::Range(0, radiance.rows), [&](const cv::Range& rows) {
    for (int row = rows.start; row < rows.end; ++row) {
      Rng row_rng = noise_rng.Fork(static_cast<uint64_t>(row));
      const cv::Vec3f* src = linear.ptr<cv::Vec3f>(row);
      cv::Vec3b* dst = out.ptr<cv::Vec3b>(row);
      for (int col = 0; col < radiance.cols; ++col) {
        for (int c = 0; c < 3; ++c) {
          const float v = std::pow(std::clamp(src[col][c], 0.0f, 1.0f), inv_gamma);
          float value = 255.0f * v;
          if (sigma > 0) value += sigma * std::sqrt(0.2f + 0.8f * v) * static_cast<float>(row_rng.Normal());
          dst[col][c] = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
        }
      }
    }
  });
  if (effects.jpeg_quality > 0) {
    std::vector<uint8_t> buffer;
    cv::Mat bgr;
    cv::cvtColor(out, bgr, cv::COLOR_RGB2BGR);
    cv::imencode(".jpg", bgr, buffer, {cv::IMWRITE_JPEG_QUALITY, effects.jpeg_quality});
    bgr = cv::imdecode(buffer, cv::IMREAD_COLOR);
    THROW_CHECK(!bgr.empty()) << "JPEG round trip failed";
    cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
  }
  return out;
}

}  // namespace igev::synthetic
