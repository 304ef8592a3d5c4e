#include "stereo/stereo_matcher.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/stereo_resample.h"
#include "stereo/core/runtime.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/state_dict.h"
#include "stereo/igev_stereo.h"

namespace igev::stereo {

void StereoMatcherOptions::Check() const {
  THROW_CHECK(!weights.empty()) << "StereoMatcherOptions.weights: no checkpoint given";
  THROW_CHECK_GE(iterations, 1) << "StereoMatcherOptions.iterations";
  THROW_CHECK(max_disp >= 32 && max_disp % 32 == 0) << "StereoMatcherOptions.max_disp must be a positive multiple of 32, got "
                                                     << max_disp;
  THROW_CHECK_GE(adaptive_threshold, 0.0) << "StereoMatcherOptions.adaptive_threshold";
  THROW_CHECK(input_scale > 0 && input_scale <= 4) << "StereoMatcherOptions.input_scale must be in (0, 4], got "
                                                   << input_scale;
}

namespace {

// Decoded image and whether it was single-channel. The stored pixel grid is used (no EXIF
// rotation), as PIL's Image.open in the authors' demo.
struct DecodedImage {
  cv::Mat rgb;
  bool grayscale = false;
};

DecodedImage ReadRgbChecked(const std::string& path) {
  if (!FileExists(path)) {
    if (DirExists(path)) THROW_DATA_ERROR(path) << "is a directory, expected an image file";
    THROW_DATA_ERROR(path) << "image file does not exist";
  }
  cv::Mat raw;
  try {
    raw = cv::imread(path, cv::IMREAD_UNCHANGED | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    THROW_DATA_ERROR(path) << "cannot decode image: " << e.what();
  }
  if (raw.empty()) THROW_DATA_ERROR(path) << "cannot decode image (corrupt or unsupported format)";
  if (raw.depth() != CV_8U) {
    THROW_DATA_ERROR(path) << "expected an 8-bit image, got " << (raw.depth() == CV_16U ? "16-bit" : "non-8-bit")
                           << " samples";
  }
  DecodedImage out;
  switch (raw.channels()) {
    case 1:
      out.grayscale = true;
      cv::cvtColor(raw, out.rgb, cv::COLOR_GRAY2RGB);
      break;
    case 3:
      cv::cvtColor(raw, out.rgb, cv::COLOR_BGR2RGB);
      break;
    case 4:
      cv::cvtColor(raw, out.rgb, cv::COLOR_BGRA2RGB);
      break;
    default:
      THROW_DATA_ERROR(path) << "unsupported channel count " << raw.channels();
  }
  return out;
}

// (H,W,3) 8-bit or float RGB → (1,3,H,W) float32 in 0..255.
torch::Tensor ToTensor(const cv::Mat& rgb) {
  cv::Mat image = rgb.isContinuous() ? rgb : rgb.clone();
  const auto dtype = image.depth() == CV_8U ? torch::kUInt8 : torch::kFloat32;
  return torch::from_blob(image.data, {image.rows, image.cols, 3}, dtype)
      .permute({2, 0, 1})
      .unsqueeze(0)
      .to(torch::kFloat32)
      .contiguous();
}

// The volume range at the network's input size: max_disp scaled with the image, up to a multiple of 32.
int NetworkMaxDisparity(const StereoMatcherOptions& options) {
  if (options.input_scale == 1.0) return options.max_disp;
  return std::max(32, static_cast<int>(std::ceil(options.max_disp * options.input_scale / 32.0 - 1e-9)) * 32);
}

}  // namespace

StereoPairImages ReadStereoPair(const std::string& left_path, const std::string& right_path) {
  DecodedImage left = ReadRgbChecked(left_path);
  DecodedImage right = ReadRgbChecked(right_path);
  if (left.grayscale != right.grayscale) {
    const std::string& gray = left.grayscale ? left_path : right_path;
    const std::string& colour = left.grayscale ? right_path : left_path;
    THROW_DATA_ERROR(gray) << "is grayscale but its partner " << colour
                           << " is colour; a stereo pair must be both grayscale or both colour";
  }
  if (left.rgb.size() != right.rgb.size()) {
    THROW_DATA_ERROR(right_path) << "is " << right.rgb.cols << "x" << right.rgb.rows << " but the left image "
                                 << left_path << " is " << left.rgb.cols << "x" << left.rgb.rows
                                 << "; a rectified pair must have one size";
  }
  StereoPairImages pair;
  pair.left_rgb = std::move(left.rgb);
  pair.right_rgb = std::move(right.rgb);
  pair.grayscale = left.grayscale;
  return pair;
}

struct StereoMatcher::Impl {
  StereoMatcherOptions options;
  IGEVStereo net{nullptr};
  torch::Device device{torch::kCPU};
  double last_seconds = 0;
};

StereoMatcher::StereoMatcher(const StereoMatcherOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  core::SetNumThreads(options.num_threads);
  if (options.caching_allocator) core::EnableCachingCpuAllocator();
  impl_->device = torch::Device(core::CheckDeviceName(options.device));
  const std::string& weights = options.weights;
  if (!FileExists(weights)) {
    if (DirExists(weights)) THROW_DATA_ERROR(weights) << "is a directory, expected an IGEV-Stereo checkpoint file";
    THROW_DATA_ERROR(weights) << "weights file does not exist";
  }
  IGEVStereoOptions net_options;
  net_options.iterations = options.iterations;
  net_options.bf16 = options.bf16;
  net_options.adaptive_threshold = options.adaptive_threshold;
  net_options.max_disp = NetworkMaxDisparity(options);
  impl_->net = IGEVStereo(net_options);
  try {
    core::LoadStateDictStrict(*impl_->net, core::LoadCheckpoint(weights, "module."), weights);
  } catch (const DataError&) {
    throw;
  } catch (const Error& e) {
    // The strict-load report starts with the file name and lists every bad key: keep the head.
    std::string report = e.what();
    if (report.rfind(weights + ": ", 0) == 0) report = report.substr(weights.size() + 2);
    std::istringstream lines(report);
    std::string line, shortened;
    int n = 0;
    while (std::getline(lines, line)) {
      if (n++ < 12) shortened += (n > 1 ? "\n" : "") + line;
    }
    if (n > 12) shortened += "\n  ... (" + std::to_string(n - 12) + " more lines)";
    throw DataError(weights, "not an IGEV-Stereo checkpoint: " + shortened);
  } catch (const c10::Error& e) {
    THROW_DATA_ERROR(weights) << "cannot load checkpoint: " << e.what_without_backtrace();
  }
  impl_->net->to(impl_->device);
  impl_->net->eval();
  std::ostringstream scale_note;
  if (options.input_scale != 1.0) {
    scale_note << ", input resized by " << options.input_scale << " (volume up to " << net_options.max_disp << " px)";
  }
  LOG_INFO << "IGEV-Stereo: " << weights << ", " << options.iterations << " iterations, device " << options.device << ", "
           << at::get_num_threads() << " threads" << scale_note.str();
}

StereoMatcher::~StereoMatcher() = default;

const StereoMatcherOptions& StereoMatcher::options() const { return impl_->options; }

double StereoMatcher::last_seconds() const { return impl_->last_seconds; }

cv::Mat StereoMatcher::Match(const cv::Mat& left_rgb, const cv::Mat& right_rgb) {
  auto valid = [](const cv::Mat& m) { return !m.empty() && (m.type() == CV_8UC3 || m.type() == CV_32FC3); };
  THROW_CHECK(valid(left_rgb) && valid(right_rgb)) << "StereoMatcher::Match expects CV_8UC3 or CV_32FC3 RGB images";
  THROW_CHECK(left_rgb.size() == right_rgb.size() && left_rgb.type() == right_rgb.type())
      << "left and right images differ: " << left_rgb.cols << "x" << left_rgb.rows << " vs " << right_rgb.cols << "x"
      << right_rgb.rows;
  Timer timer;
  const double scale = impl_->options.input_scale;
  cv::Mat net_left = left_rgb, net_right = right_rgb;
  if (scale != 1.0) {
    // Float before resizing (the authors' order for every resize ahead of a network): OpenCV's 8-bit
    // bilinear path rounds through fixed point.
    cv::Mat float_left, float_right;
    left_rgb.convertTo(float_left, CV_32FC3);
    right_rgb.convertTo(float_right, CV_32FC3);
    io::ResizeStereoPair(float_left, float_right, scale, &net_left, &net_right);
  }
  torch::InferenceMode inference;
  const torch::Tensor left = ToTensor(net_left).to(impl_->device);
  const torch::Tensor right = ToTensor(net_right).to(impl_->device);
  const torch::Tensor disparity =
      impl_->net->forward(left, right, /*test_mode=*/true).disparity.to(torch::kCPU, torch::kFloat32).contiguous();
  cv::Mat out(net_left.rows, net_left.cols, CV_32FC1);
  std::memcpy(out.data, disparity.data_ptr<float>(), sizeof(float) * out.total());
  if (scale != 1.0) out = io::ResizeDisparity(out, left_rgb.size());
  impl_->last_seconds = timer.ElapsedSeconds();
  return out;
}

cv::Mat StereoMatcher::MatchFiles(const std::string& left_path, const std::string& right_path) {
  const StereoPairImages pair = ReadStereoPair(left_path, right_path);
  return Match(pair.left_rgb, pair.right_rgb);
}

}  // namespace igev::stereo
