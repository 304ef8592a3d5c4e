#include "stereo/core/inference_options.h"

#include "io/base/check.h"

namespace igev::core {

void InferenceOptions::CheckInference(const std::string& owner) const {
  THROW_CHECK_GE(iterations, 1) << owner << ".iterations";
  THROW_CHECK_GE(adaptive_threshold, 0.0) << owner << ".adaptive_threshold";
  THROW_CHECK_GE(adaptive_min_iterations, 1) << owner << ".adaptive_min_iterations";
}

}  // namespace igev::core
