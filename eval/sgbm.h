// OpenCV StereoSGBM (Hirschmüller 2008, semi-global block matching) as the classical baseline every
// stereo report compares against, with one fixed, documented configuration and a dense output.
//
// Configuration (tuned once on training pairs of ../shared/data and then fixed; criterion: the
// authors' Middlebury column, bad-2 on non-occluded pixels, per-image mean, on Middlebury 2014-Q,
// with Middlebury v2 as the check):
//   numDisparities   the dataset's maximum disparity (Middlebury ndisp, v2 info.txt, ...) + 1 rounded
//                    up to a multiple of 16; a per-dataset default where the dataset gives none
//                    (SgbmDefaultMaxDisparity: KITTI 191, ETH3D 63, Scene Flow 191).
//   blockSize 3, P1 = 8·cn·bs², P2 = 32·cn·bs² (OpenCV's documented choice), cn = 3 (colour),
//   MODE_SGBM_3WAY, uniquenessRatio 10, speckleWindowSize 100, speckleRange 2, disp12MaxDiff 1,
//   preFilterCap 63.
// Tuning grid (MB14-Q bad-2 noc / v2 bad-2 noc, %): blockSize 3/5/7 x mode
// hh/3way/sgbm x uniqueness 5/10/15: best 3 / 3way / 10 = 9.24 / 4.22 (bs 5 hh 10: 10.61 / 4.84;
// bs 7 sgbm 15: 11.97 / 5.34). Then one at a time: speckle window 0/50/200 = 9.95/9.52/9.82,
// speckle range 1/4 = 9.53/9.49, disp12MaxDiff -1..2 no change, grey 9.72 / 3.64, preFilterCap
// 31 = 9.48 / 3.80, 15 = 10.19 / 3.77; without the hole filling 17.37 / 9.64.
// OpenCV marks pixels it cannot match (left border, failed uniqueness / left-right check,
// speckles) invalid. Benchmarks need a value everywhere, so by default those holes are filled by
// the KITTI devkit's background interpolation (FillInvalidBackground): each horizontal run of
// invalid pixels gets the smaller (farther) of its two valid neighbours, runs touching the image
// border extend the one neighbour they have, and rows with no valid pixel copy the nearest row.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "io/stereo_datasets.h"

namespace igev::eval {

// Maximum disparity assumed for a pair whose dataset states none: KITTI 191 and Scene Flow 191 (the
// authors' max_disp 192 volume), ETH3D 63 (two-view GT stays below 64), Middlebury 2014 / v2 /
// 2005-2006 always carry their own bound (calib.txt ndisp, info.txt, 255 / scale).
double SgbmDefaultMaxDisparity(io::StereoDataset dataset);

enum class SgbmMode { kSgbm, kHH, kSgbm3Way, kHH4 };
std::string SgbmModeName(SgbmMode mode);     // "sgbm", "hh", "3way", "hh4"
SgbmMode ParseSgbmMode(const std::string& name);

struct SgbmOptions {
  // Number of disparities (multiple of 16); 0 derives it per pair from the pair's max disparity
  // (SgbmNumDisparities).
  int num_disparities = 0;
  // Matching window side, odd, 1..11 (tuning: 3 beat 5 and 7).
  int block_size = 3;
  // Smoothness penalties: P1 = p1_factor·cn·bs², P2 = p2_factor·cn·bs² (OpenCV sample: 8 and 32).
  int p1_factor = 8;
  int p2_factor = 32;
  // Aggregation: kSgbm3Way (5 paths, fastest, and best on the tuning pairs), kHH = 8 paths,
  // kSgbm = 5 paths single-pass, kHH4 = 4 paths.
  SgbmMode mode = SgbmMode::kSgbm3Way;
  // Margin in % by which the best cost must beat the second best (0 disables), 5..15 typical.
  int uniqueness_ratio = 10;
  // Speckle filter: connected regions below this many pixels whose disparity varies by at most
  // speckle_range (pixels) are invalidated; 0 disables.
  int speckle_window_size = 100;
  int speckle_range = 2;
  // Left-right check tolerance in pixels; < 0 disables.
  int disp12_max_diff = 1;
  // Clip of the x-derivative prefilter.
  int pre_filter_cap = 63;
  // Match the RGB images (cn = 3) rather than grey (cn = 1).
  bool use_color = true;
  // Fill OpenCV's invalid pixels with FillInvalidBackground (dense output, as benchmarks require).
  bool fill_invalid = true;
  // Match the pair resized by this factor (bilinear, max disparity scaled alike; holes filled at
  // that size) and resize the disparity back (io/stereo_resample.h). 1: the input size. (0, 4].
  double input_scale = 1.0;

  void Check() const;
};

// numDisparities for a pair whose disparities are at most max_disparity: ceil((max + 1) / 16) · 16,
// at least 16. Returns options.num_disparities when it is set.
int SgbmNumDisparities(double max_disparity, const SgbmOptions& options);

// Fills non-finite pixels of a CV_32FC1 disparity in place, as the KITTI devkit's
// interpolateBackground does (see the file comment). An all-invalid map becomes 0.
void FillInvalidBackground(cv::Mat* disparity);

class SgbmMatcher {
 public:
  explicit SgbmMatcher(const SgbmOptions& options = {});

  // left/right: CV_8UC3 RGB (io::ReadImageRgb) or CV_8UC1, one size. max_disparity: the pair's
  // bound (used when options.num_disparities is 0). Returns CV_32FC1 disparity in pixels,
  // positive; NaN where OpenCV found no match unless fill_invalid is set.
  cv::Mat Match(const cv::Mat& left, const cv::Mat& right, double max_disparity) const;

  // The raw OpenCV output of the last call, before filling: fraction of valid pixels.
  double last_valid_fraction() const { return last_valid_fraction_; }
  const SgbmOptions& options() const { return options_; }

 private:
  SgbmOptions options_;
  mutable double last_valid_fraction_ = 0;
};

}  // namespace igev::eval
