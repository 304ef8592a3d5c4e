#include "apps/igev_stereo_method.h"

#include <opencv2/core.hpp>

namespace igev::apps {

std::string IgevStereoMethod::description() const {
  const auto& o = matcher_.options();
  return "IGEV-Stereo weights=" + o.weights + " iterations=" + std::to_string(o.iterations) +
         " max_disp=" + std::to_string(o.max_disp) + " device=" + o.device +
         (o.input_scale != 1.0 ? " on the pair resized by " + cv::format("%.2f", o.input_scale) : std::string());
}

}  // namespace igev::apps
