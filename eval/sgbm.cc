#include "eval/sgbm.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/stereo_resample.h"

namespace igev::eval {
namespace {

int OpenCvMode(SgbmMode mode) {
  switch (mode) {
    case SgbmMode::kSgbm: return cv::StereoSGBM::MODE_SGBM;
    case SgbmMode::kHH: return cv::StereoSGBM::MODE_HH;
    case SgbmMode::kSgbm3Way: return cv::StereoSGBM::MODE_SGBM_3WAY;
    case SgbmMode::kHH4: return cv::StereoSGBM::MODE_HH4;
  }
  return cv::StereoSGBM::MODE_SGBM;
}

// Fills the invalid runs of one line (stride `step` floats apart, n values) in place; returns false
// when the line has no valid value.
bool FillLine(float* v, int n, int step) {
  int first = -1, last = -1;
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(v[i * step])) {
      if (first < 0) first = i;
      last = i;
    }
  }
  if (first < 0) return false;
  for (int i = 0; i < first; ++i) v[i * step] = v[first * step];
  for (int i = last + 1; i < n; ++i) v[i * step] = v[last * step];
  int prev = first;
  for (int i = first + 1; i <= last; ++i) {
    if (!std::isfinite(v[i * step])) continue;
    if (i > prev + 1) {
      const float fill = std::min(v[prev * step], v[i * step]);  // background = smaller disparity
      for (int k = prev + 1; k < i; ++k) v[k * step] = fill;
    }
    prev = i;
  }
  return true;
}

}  // namespace

double SgbmDefaultMaxDisparity(io::StereoDataset dataset) {
  switch (dataset) {
    case io::StereoDataset::kKitti:
    case io::StereoDataset::kSceneFlow: return 191;
    case io::StereoDataset::kEth3d: return 63;
    case io::StereoDataset::kMiddlebury2014:
    case io::StereoDataset::kMiddlebury2001: return 255;
  }
  return 191;
}

std::string SgbmModeName(SgbmMode mode) {
  switch (mode) {
    case SgbmMode::kSgbm: return "sgbm";
    case SgbmMode::kHH: return "hh";
    case SgbmMode::kSgbm3Way: return "3way";
    case SgbmMode::kHH4: return "hh4";
  }
  return "unknown";
}

SgbmMode ParseSgbmMode(const std::string& name) {
  for (SgbmMode m : {SgbmMode::kSgbm, SgbmMode::kHH, SgbmMode::kSgbm3Way, SgbmMode::kHH4}) {
    if (SgbmModeName(m) == name) return m;
  }
  THROW_CHECK(false) << "unknown SGBM mode '" << name << "' (known: sgbm, hh, 3way, hh4)";
  return SgbmMode::kSgbm;
}

void SgbmOptions::Check() const {
  THROW_CHECK(num_disparities >= 0 && num_disparities % 16 == 0)
      << "num_disparities must be 0 (per pair) or a positive multiple of 16, got " << num_disparities;
  THROW_CHECK(block_size >= 1 && block_size <= 11 && block_size % 2 == 1)
      << "block_size must be odd in 1..11, got " << block_size;
  THROW_CHECK(p1_factor >= 0 && p2_factor > p1_factor)
      << "need 0 <= p1_factor < p2_factor, got " << p1_factor << ", " << p2_factor;
  THROW_CHECK(uniqueness_ratio >= 0 && uniqueness_ratio <= 100) << "uniqueness_ratio must be in 0..100";
  THROW_CHECK(speckle_window_size >= 0 && speckle_range >= 0) << "speckle settings must be >= 0";
  THROW_CHECK(pre_filter_cap >= 1 && pre_filter_cap <= 63) << "pre_filter_cap must be in 1..63";
  THROW_CHECK(input_scale > 0 && input_scale <= 4) << "input_scale must be in (0, 4], got " << input_scale;
}

int SgbmNumDisparities(double max_disparity, const SgbmOptions& options) {
  if (options.num_disparities > 0) return options.num_disparities;
  THROW_CHECK(std::isfinite(max_disparity) && max_disparity > 0)
      << "SGBM needs the pair's maximum disparity (or a fixed num_disparities), got " << max_disparity;
  const int levels = static_cast<int>(std::ceil(max_disparity)) + 1;
  return std::max(16, (levels + 15) / 16 * 16);
}

void FillInvalidBackground(cv::Mat* disparity) {
  THROW_CHECK(disparity != nullptr && disparity->type() == CV_32FC1) << "FillInvalidBackground: expects CV_32FC1";
  cv::Mat& d = *disparity;
  std::vector<char> row_ok(d.rows, 0);
  for (int r = 0; r < d.rows; ++r) row_ok[r] = FillLine(d.ptr<float>(r), d.cols, 1);
  // Rows with nothing valid copy the nearest filled row (the devkit extrapolates vertically).
  int any = -1;
  for (int r = 0; r < d.rows; ++r) {
    if (row_ok[r]) any = r;
  }
  if (any < 0) {
    d.setTo(0);
    return;
  }
  for (int r = 0; r < d.rows; ++r) {
    if (row_ok[r]) continue;
    int best = -1;
    for (int k = 1; best < 0 && k < d.rows; ++k) {
      if (r - k >= 0 && row_ok[r - k]) best = r - k;
      else if (r + k < d.rows && row_ok[r + k]) best = r + k;
    }
    d.row(best).copyTo(d.row(r));
  }
}

SgbmMatcher::SgbmMatcher(const SgbmOptions& options) : options_(options) { options_.Check(); }

cv::Mat SgbmMatcher::Match(const cv::Mat& left, const cv::Mat& right, double max_disparity) const {
  THROW_CHECK(!left.empty() && !right.empty()) << "SGBM: empty image";
  THROW_CHECK(left.size() == right.size()) << "SGBM: left " << left.cols << "x" << left.rows << " and right "
                                           << right.cols << "x" << right.rows << " differ in size";
  THROW_CHECK(left.type() == right.type() && (left.type() == CV_8UC3 || left.type() == CV_8UC1))
      << "SGBM: expects two CV_8UC3 (RGB) or CV_8UC1 images";
  cv::Mat l = left, r = right;
  if (!options_.use_color && left.channels() == 3) {
    cv::cvtColor(left, l, cv::COLOR_RGB2GRAY);
    cv::cvtColor(right, r, cv::COLOR_RGB2GRAY);
  }
  const double scale = options_.input_scale;
  if (scale != 1.0) {
    cv::Mat scaled_left, scaled_right;
    io::ResizeStereoPair(l, r, scale, &scaled_left, &scaled_right);
    l = scaled_left;
    r = scaled_right;
  }
  const int cn = l.channels();
  const int bs = options_.block_size;
  const int num_disp = SgbmNumDisparities(max_disparity * scale, options_);
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      /*minDisparity=*/0, num_disp, bs, options_.p1_factor * cn * bs * bs, options_.p2_factor * cn * bs * bs,
      options_.disp12_max_diff, options_.pre_filter_cap, options_.uniqueness_ratio, options_.speckle_window_size,
      options_.speckle_range, OpenCvMode(options_.mode));
  cv::Mat raw;
  sgbm->compute(l, r, raw);  // CV_16SC1, disparity · 16; invalid = (minDisparity − 1) · 16
  cv::Mat disp(raw.size(), CV_32FC1);
  int64_t valid = 0;
  for (int y = 0; y < raw.rows; ++y) {
    const int16_t* in = raw.ptr<int16_t>(y);
    float* out = disp.ptr<float>(y);
    for (int x = 0; x < raw.cols; ++x) {
      if (in[x] >= 0) {
        out[x] = in[x] / 16.0f;
        ++valid;
      } else {
        out[x] = std::numeric_limits<float>::quiet_NaN();
      }
    }
  }
  last_valid_fraction_ = static_cast<double>(valid) / std::max<int64_t>(1, raw.total());
  if (options_.fill_invalid) FillInvalidBackground(&disp);
  return scale != 1.0 ? io::ResizeDisparity(disp, left.size()) : disp;
}

}  // namespace igev::eval
