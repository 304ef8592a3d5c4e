// IGEV-Stereo as an eval::StereoMethod, for the commands that score it beside SGBM
// (igev_eval_stereo, igev_eval_mvs).
#pragma once

#include <string>

#include "eval/stereo_metrics_run.h"
#include "stereo/stereo_matcher.h"

namespace igev::apps {

// The stereo controller (the authors' demo path: RGB 0..255, replicate padding to multiples of 32,
// `iterations` test-mode updates, unpadding), at its options' input scale.
class IgevStereoMethod : public eval::StereoMethod {
 public:
  explicit IgevStereoMethod(const stereo::StereoMatcherOptions& options) : matcher_(options) {}
  std::string name() const override { return "igev"; }
  std::string description() const override;
  cv::Mat Compute(const cv::Mat& left_rgb, const cv::Mat& right_rgb, const io::StereoSampleInfo&) override {
    return matcher_.Match(left_rgb, right_rgb);
  }

 private:
  stereo::StereoMatcher matcher_;
};

}  // namespace igev::apps
