// RunStereo: the body of the igev_stereo command. Finds the pairs (two files, two folders, or two
// glob patterns), validates all of them before anything is written, runs the StereoMatcher on each
// and writes per pair into the output folder (all atomically):
//   <name>_disp.pfm        disparity, float32 PFM (positive, pixels)
//   <name>_disp.png        16-bit PNG, KITTI convention: round(d·256), 0 = invalid (d <= 0)
//   <name>_disp_color.png  colourised disparity (turbo, robust range)
// and, with a calibration (Middlebury calib.txt, or focal length + baseline):
//   <name>_depth.pfm       depth Z = baseline·f / (d + doffs), float32 PFM, 0 = invalid
//   <name>_cloud.ply       coloured point cloud of the left view (binary PLY, camera frame)
// <name> is the image file name without extension, prefixed by as many parent folder names as
// make the names of all pairs unique (KITTI: 000000_10; Middlebury scenes/im0.png: Adirondack_im0).
#pragma once

#include <string>
#include <vector>

#include "stereo/stereo_matcher.h"

namespace igev::stereo {

struct StereoPairPaths {
  std::string left, right;
  std::string name;  // output name stem
};

// left/right: two image files; two folders (pairs are the image files with equal names in both);
// or two glob patterns (sorted expansions paired in order; the counts must match). Throws
// igev::DataError naming what is missing or unpaired. Image extensions: png jpg jpeg ppm pgm bmp tif tiff webp.
std::vector<StereoPairPaths> FindStereoPairs(const std::string& left, const std::string& right);

struct StereoRunOptions {
  std::string left, right;  // see FindStereoPairs
  std::string output_dir;   // created if needed
  // Calibration for depth and point clouds: a Middlebury calib.txt path, "auto" (calib.txt beside
  // each left image), or "" (then focal + baseline if both > 0, else disparity outputs only).
  std::string calib;
  double focal = 0;     // pixels (with baseline, instead of calib.txt)
  double baseline = 0;  // depth unit
  double doffs = 0;     // principal-point x-offset cx1 − cx0 added to the disparity
  double cx = -1, cy = -1;  // principal point for the point cloud; < 0: image centre
  bool write_pfm = true;
  bool write_png16 = true;
  bool write_color = true;
  bool write_depth = true;  // when calibrated
  bool write_cloud = true;  // when calibrated
  StereoMatcherOptions matcher;

  void Check() const;
};

struct StereoPairResult {
  std::string name;
  int width = 0, height = 0;
  double seconds = 0;
  double min_disparity = 0, max_disparity = 0, mean_disparity = 0;
  std::vector<std::string> outputs;  // files written
};

// Runs every pair. Throws (before writing anything) for bad options, unreadable weights, and any
// missing, unreadable or mismatched input of any pair.
std::vector<StereoPairResult> RunStereo(const StereoRunOptions& options);

// The 16-bit KITTI encoding of a disparity map: round(d·256) clamped to [0, 65535], 0 where d is
// not finite or <= 0.
cv::Mat EncodeDisparityPng16(const cv::Mat& disparity);

}  // namespace igev::stereo
