// The stereo controller: a rectified pair in, a disparity map out, reproducing the authors' demo
// path (IGEV-Stereo/demo_imgs.py) exactly: images read as 8-bit RGB (grayscale tiled to 3
// channels, alpha dropped, as PIL's convert('RGB')), fed as float 0..255, replicate-padded to
// multiples of 32 (InputPadder, split [w//2, w−w//2, h//2, h−h//2]), `iterations` GRU updates in
// test mode, and the padding cropped off. No LibTorch in this header (pimpl), so apps and the
// evaluation code can use it as a plain library.
//
// Disparity convention: CV_32FC1 of the left image's size, positive, in pixels: the left pixel
// (x, y) matches the right pixel (x − d, y).
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace igev::stereo {

struct StereoMatcherOptions {
  // Checkpoint: the authors' .pth (OrderedDict with 'module.' prefixes) or ours
  // ({'model': ...}). Required: the caller resolves defaults (apps use apps::DefaultModelPath).
  std::string weights;
  // GRU iterations in test mode (demo_imgs.py --valid_iters 32; save_disp.py uses 16 for KITTI).
  int iterations = 32;
  // Maximum disparity of the gwc volume, in pixels of the input (--max_disp 192; multiple of 32). The
  // network's volume spans max_disp · input_scale rounded up to a multiple of 32, so that it covers
  // the same disparities at any scale.
  int max_disp = 192;
  // "cpu", "cuda" or "cuda:N" (CUDA only when LibTorch has it).
  std::string device = "cpu";
  // LibTorch intra-op threads; <= 0: all cores.
  int num_threads = 0;
  // Process-wide: install the core's caching CPU allocator (stereo/core/cpu_allocator.h: huge
  // pages, freed blocks reused), which halves the CPU time of the non-iterative stages here.
  bool caching_allocator = true;
  // bfloat16 inference on CPU (IGEVStereoOptions.bf16): faster where the CPU has AVX512-BF16,
  // small disparity differences. Off: the float32 path.
  bool bf16 = false;
  // > 0: stop the GRU iterations once the mean |update| falls below this many pixels (after 4;
  // IGEVStereoOptions.adaptive_threshold). 0: always `iterations`.
  double adaptive_threshold = 0;
  // Resize both images by this factor before the network (bilinear), and the disparity back to the
  // input size (bilinear), multiplied by input width / network width. Below 1 for large images on a
  // CPU (time and memory fall with the square); above 1 to give the network more pixels per unit of
  // disparity (the shipped model, trained on small crops, is more accurate at 2 on every real set
  // measured; data/README.md). 1: the authors' path exactly, no resampling. (0, 4].
  double input_scale = 1.0;

  // Throws igev::Error naming the bad field.
  void Check() const;
};

// A decoded pair, validated: both 8-bit RGB (CV_8UC3) of one size; `grayscale` when both inputs
// were single-channel (tiled to RGB).
struct StereoPairImages {
  cv::Mat left_rgb, right_rgb;
  bool grayscale = false;
};

// Reads and validates a pair. Throws igev::DataError naming the file for a missing or unreadable
// image, an image that is not 8-bit, a grayscale image paired with a colour one, or sizes that
// differ.
StereoPairImages ReadStereoPair(const std::string& left_path, const std::string& right_path);

class StereoMatcher {
 public:
  // Loads the network and the weights (strictly: every key and shape must match). Throws
  // igev::DataError / igev::Error naming the weights file if it is missing or not an IGEV-Stereo
  // checkpoint, igev::Error for bad options.
  explicit StereoMatcher(const StereoMatcherOptions& options);
  ~StereoMatcher();
  StereoMatcher(const StereoMatcher&) = delete;
  StereoMatcher& operator=(const StereoMatcher&) = delete;

  // left/right: CV_8UC3 RGB (as io::ReadImageRgb returns) or CV_32FC3 RGB in 0..255, one size,
  // at least 1×1. Returns the disparity (CV_32FC1, left image size).
  cv::Mat Match(const cv::Mat& left_rgb, const cv::Mat& right_rgb);
  // ReadStereoPair + Match.
  cv::Mat MatchFiles(const std::string& left_path, const std::string& right_path);

  const StereoMatcherOptions& options() const;
  // Wall-clock seconds of the last Match (network only, without image reading).
  double last_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace igev::stereo
