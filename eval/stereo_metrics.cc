#include "eval/stereo_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"

namespace igev::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void CheckMapPair(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& mask, const char* what) {
  THROW_CHECK(!pred.empty() && !gt.empty()) << what << ": empty disparity map";
  THROW_CHECK(pred.type() == CV_32FC1) << what << ": the prediction must be CV_32FC1, got type " << pred.type();
  THROW_CHECK(gt.type() == CV_32FC1) << what << ": the ground truth must be CV_32FC1, got type " << gt.type();
  THROW_CHECK(pred.size() == gt.size()) << what << ": prediction " << pred.cols << "x" << pred.rows
                                        << " and ground truth " << gt.cols << "x" << gt.rows << " differ in size";
  if (!mask.empty()) {
    THROW_CHECK(mask.type() == CV_8UC1) << what << ": masks must be CV_8UC1, got type " << mask.type();
    THROW_CHECK(mask.size() == gt.size()) << what << ": mask " << mask.cols << "x" << mask.rows
                                          << " and ground truth " << gt.cols << "x" << gt.rows << " differ in size";
  }
}

bool GtEvaluated(float g, const StereoMetricsOptions& options) {
  if (!std::isfinite(g)) return false;
  return options.max_gt_disparity <= 0 || std::abs(g) < options.max_gt_disparity;
}

}  // namespace

void StereoMetricsOptions::Check() const {
  THROW_CHECK(std::isfinite(max_gt_disparity)) << "max_gt_disparity must be finite";
  THROW_CHECK(std::isfinite(d1_abs_px) && d1_abs_px >= 0) << "d1_abs_px must be >= 0, got " << d1_abs_px;
  THROW_CHECK(std::isfinite(d1_rel) && d1_rel >= 0) << "d1_rel must be >= 0, got " << d1_rel;
}

StereoErrorCounts& StereoErrorCounts::operator+=(const StereoErrorCounts& other) {
  num_pixels += other.num_pixels;
  sum_error += other.sum_error;
  for (int i = 0; i < kNumBadThresholds; ++i) num_bad[i] += other.num_bad[i];
  num_d1_kitti += other.num_d1_kitti;
  num_nonfinite_pred += other.num_nonfinite_pred;
  return *this;
}

StereoMetricValues ToValues(const StereoErrorCounts& counts) {
  StereoMetricValues values;
  values.num_pixels = counts.num_pixels;
  if (counts.num_pixels == 0) {
    values.epe = values.d1_kitti = kNaN;
    for (double& b : values.bad) b = kNaN;
    return values;
  }
  values.num_images = 1;
  const double n = static_cast<double>(counts.num_pixels);
  values.epe = counts.sum_error / n;
  for (int i = 0; i < kNumBadThresholds; ++i) values.bad[i] = 100.0 * counts.num_bad[i] / n;
  values.d1_kitti = 100.0 * counts.num_d1_kitti / n;
  return values;
}

StereoErrorCounts ComputeStereoErrors(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& mask,
                                      const StereoMetricsOptions& options) {
  options.Check();
  CheckMapPair(pred, gt, mask, "ComputeStereoErrors");
  StereoErrorCounts counts;
  // Per-row partial sums keep the double accumulation exact enough and the loop simple.
  for (int r = 0; r < gt.rows; ++r) {
    const float* p = pred.ptr<float>(r);
    const float* g = gt.ptr<float>(r);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(r);
    double row_sum = 0;
    for (int c = 0; c < gt.cols; ++c) {
      if (m != nullptr && m[c] == 0) continue;
      if (!GtEvaluated(g[c], options)) continue;
      ++counts.num_pixels;
      if (!std::isfinite(p[c])) {
        ++counts.num_nonfinite_pred;
        row_sum = std::numeric_limits<double>::infinity();
        for (int64_t& b : counts.num_bad) ++b;
        ++counts.num_d1_kitti;
        continue;
      }
      // The authors compute the error in float32; double here differs only below 1e-7 px.
      const double err = std::abs(static_cast<double>(p[c]) - static_cast<double>(g[c]));
      row_sum += err;
      for (int i = 0; i < kNumBadThresholds; ++i) {
        if (err > kBadThresholds[i]) ++counts.num_bad[i];
      }
      if (err > options.d1_abs_px && err > options.d1_rel * std::abs(static_cast<double>(g[c]))) {
        ++counts.num_d1_kitti;
      }
    }
    counts.sum_error += row_sum;
  }
  return counts;
}

StereoImageErrors ComputeStereoImageErrors(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& valid,
                                           const cv::Mat& nonocc, const StereoMetricsOptions& options) {
  CheckMapPair(pred, gt, valid, "ComputeStereoImageErrors (valid mask)");
  StereoImageErrors errors;
  errors.all = ComputeStereoErrors(pred, gt, valid, options);
  if (!nonocc.empty()) {
    CheckMapPair(pred, gt, nonocc, "ComputeStereoImageErrors (non-occlusion mask)");
    cv::Mat noc_mask;
    if (valid.empty()) {
      noc_mask = nonocc;
    } else {
      cv::bitwise_and(valid != 0, nonocc != 0, noc_mask);
    }
    errors.noc = ComputeStereoErrors(pred, gt, noc_mask, options);
    errors.has_noc = true;
  }
  return errors;
}

StereoMetricValues MeanOfImages(const std::vector<StereoErrorCounts>& images) {
  StereoMetricValues mean;
  mean.epe = mean.d1_kitti = 0;
  for (const StereoErrorCounts& counts : images) {
    mean.num_pixels += counts.num_pixels;
    if (counts.num_pixels == 0) continue;
    const StereoMetricValues v = ToValues(counts);
    ++mean.num_images;
    mean.epe += v.epe;
    for (int i = 0; i < kNumBadThresholds; ++i) mean.bad[i] += v.bad[i];
    mean.d1_kitti += v.d1_kitti;
  }
  if (mean.num_images == 0) {
    mean.epe = mean.d1_kitti = kNaN;
    for (double& b : mean.bad) b = kNaN;
    return mean;
  }
  const double n = mean.num_images;
  mean.epe /= n;
  for (double& b : mean.bad) b /= n;
  mean.d1_kitti /= n;
  return mean;
}

StereoMetricValues Pooled(const std::vector<StereoErrorCounts>& images) {
  StereoErrorCounts total;
  int num_images = 0;
  for (const StereoErrorCounts& counts : images) {
    total += counts;
    if (counts.num_pixels > 0) ++num_images;
  }
  StereoMetricValues values = ToValues(total);
  values.num_images = num_images;
  return values;
}

cv::Mat StereoErrorMap(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& valid,
                       const StereoMetricsOptions& options) {
  options.Check();
  CheckMapPair(pred, gt, valid, "StereoErrorMap");
  cv::Mat error(gt.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int r = 0; r < gt.rows; ++r) {
    const float* p = pred.ptr<float>(r);
    const float* g = gt.ptr<float>(r);
    const uint8_t* m = valid.empty() ? nullptr : valid.ptr<uint8_t>(r);
    float* e = error.ptr<float>(r);
    for (int c = 0; c < gt.cols; ++c) {
      if ((m != nullptr && m[c] == 0) || !GtEvaluated(g[c], options)) continue;
      e[c] = std::isfinite(p[c]) ? std::abs(p[c] - g[c]) : std::numeric_limits<float>::infinity();
    }
  }
  return error;
}

cv::Mat ColorizeStereoError(const cv::Mat& error_map, float clip_px) {
  THROW_CHECK(!error_map.empty() && error_map.type() == CV_32FC1) << "ColorizeStereoError: expects CV_32FC1";
  THROW_CHECK(clip_px > 0) << "ColorizeStereoError: clip_px must be > 0, got " << clip_px;
  cv::Mat gray(error_map.size(), CV_8UC1);
  cv::Mat known(error_map.size(), CV_8UC1);
  for (int r = 0; r < error_map.rows; ++r) {
    const float* e = error_map.ptr<float>(r);
    uint8_t* g = gray.ptr<uint8_t>(r);
    uint8_t* k = known.ptr<uint8_t>(r);
    for (int c = 0; c < error_map.cols; ++c) {
      k[c] = std::isnan(e[c]) ? 0 : 255;
      const float v = std::isnan(e[c]) ? 0.0f : std::min(e[c], clip_px) / clip_px;  // +inf saturates
      g[c] = static_cast<uint8_t>(std::lround(255.0f * std::clamp(v, 0.0f, 1.0f)));
    }
  }
  cv::Mat bgr, rgb;
  cv::applyColorMap(gray, bgr, cv::COLORMAP_TURBO);
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.setTo(cv::Scalar::all(0), known == 0);
  return rgb;
}

std::vector<StereoHeadline> AuthorsProtocol(StereoBenchmark benchmark) {
  switch (benchmark) {
    case StereoBenchmark::kSceneFlow:
    case StereoBenchmark::kKitti:
      return {{"EPE", "all", "mean"}, {"D1 (>3px)", "all", "pooled"}};
    case StereoBenchmark::kEth3d:
      return {{"bad-1", "noc", "mean"}, {"EPE", "noc", "mean"}};
    case StereoBenchmark::kMiddlebury:
      return {{"bad-2", "noc", "mean"}, {"EPE", "noc", "mean"}};
  }
  THROW_CHECK(false) << "unknown stereo benchmark";
  return {};
}

double HeadlineValue(const std::string& name, const StereoMetricValues& values) {
  if (name == "EPE") return values.epe;
  if (name == "D1 (>3px)") return values.d1_3px();
  if (name == "D1-KITTI") return values.d1_kitti;
  for (int i = 0; i < kNumBadThresholds; ++i) {
    if (name == "bad-" + std::to_string(static_cast<int>(kBadThresholds[i]))) return values.bad[i];
  }
  THROW_CHECK(false) << "unknown stereo metric '" << name << "'";
  return 0;
}

}  // namespace igev::eval
