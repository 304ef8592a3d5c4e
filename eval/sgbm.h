// OpenCV StereoSGBM (Hirschmüller 2008, semi-global block matching) as the classical baseline every
// stereo report compares against, with one fixed, documented configuration and a dense output.
//
// Configuration (tuned once on the training pairs of ../shared/data, Middlebury 2014-Q and v2 mainly,
// then fixed; the tuning grid and its numbers are in SgbmOptions' comments and the commit message):
//   numDisparities   the dataset's maximum disparity (Middlebury ndisp, v2 info.txt, ...) + 1 rounded
//                    up to a multiple of 16; a per-dataset default where the dataset gives none
//                    (SgbmDefaultMaxDisparity: KITTI 191, ETH3D 63, Scene Flow 191).
//   blockSize 5, P1 = 8·cn·bs², P2 = 32·cn·bs² (OpenCV's documented choice), cn = 3 (colour).
//   mode MODE_HH (full 8-path SGM), uniquenessRatio 10, speckleWindowSize 100, speckleRange 2,
//   disp12MaxDiff 1, preFilterCap 63.
// OpenCV marks pixels it cannot match (left border, failed uniqueness / left-right check,
// speckles) invalid. Benchmarks need a value everywhere, so by default those holes are filled by
// the KITTI devkit's background interpolation (FillInvalidBackground): each horizontal run of
// invalid pixels gets the smaller (farther) of its two valid neighbours, runs touching the image
// border extend the one neighbour they have, and rows with no valid pixel copy the nearest row.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "eval/stereo_datasets.h"

namespace igev::eval {

// Maximum disparity assumed for a pair whose dataset states none: KITTI 191 and Scene Flow 191 (the
// authors' max_disp 192 volume), ETH3D 63 (two-view GT stays below 64), Middlebury 2014 / v2 /
// 2005-2006 always carry their own bound (calib.txt ndisp, info.txt, 255 / scale).
double SgbmDefaultMaxDisparity(StereoDataset dataset);

enum class SgbmMode { kSgbm, kHH, kSgbm3Way, kHH4 };
std::string SgbmModeName(SgbmMode mode);     // "sgbm", "hh", "3way", "hh4"
SgbmMode ParseSgbmMode(const std::string& name);

struct SgbmOptions {
  // Number of disparities (multiple of 16); 0 derives it per pair from the pair's max disparity
  // (SgbmNumDisparities).
  int num_disparities = 0;
  // Matching window side, odd, 1..11 (tuning: 5 beat 3 on Middlebury 2014-Q bad-2).
  int block_size = 5;
  // Smoothness penalties: P1 = p1_factor·cn·bs², P2 = p2_factor·cn·bs² (OpenCV sample: 8 and 32).
  int p1_factor = 8;
  int p2_factor = 32;
  // Aggregation paths: kHH = 8 paths (best on the tuning pairs), kSgbm / kSgbm3Way = 5 paths.
  SgbmMode mode = SgbmMode::kHH;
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
