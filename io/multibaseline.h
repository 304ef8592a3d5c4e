// Rectified multi-baseline sets: N views of one camera, equally spaced along +x (view 0 leftmost),
// with ground-truth disparity per view step for one reference view. Read for igev_eval_mvs.
//
// Layouts (detected from the file names; `layout` forces one):
//   tsukuba          Middlebury 2001's tsukuba row: <stem>.col<k>.ppm, k = 1..N (col1 leftmost) and
//                    truedisp.<stem'>.col<r>.pgm, 8-bit, disparity per step = value / 16, 0 = unknown.
//   middlebury2003   Middlebury 2003's nine-view sequences (teddy, cones): im0.ppm .. im8.ppm (or .png),
//                    disp<r>.pgm (or .png) for r = 2 and/or 6, 8-bit, holding 4 x the disparity over 4
//                    steps (im2 to im6), so disparity per step = value / 16, 0 = unknown.
//                    disp<r>.pfm instead holds the disparity per step itself (float, 0 or non-finite =
//                    unknown): the layout `igev_synth --kind multibaseline` writes.
// Disparity per step is positive: a point at reference pixel x appears at x - k d in the view k steps
// to the right (+x) and at x + k d in the view k steps to the left.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace igev::io {

struct MultiBaselineSet {
  std::string name;                      // the folder's name
  std::string layout;                    // "tsukuba" or "middlebury2003"
  std::vector<std::string> view_paths;   // ordered along +x
  int reference = 0;                     // index into view_paths of the view with ground truth
  std::string gt_path;
  cv::Mat disparity;                     // CV_32FC1 per view step at the views' size, 0 = unknown
  cv::Size image_size;
};

struct MultiBaselineOptions {
  std::string layout = "auto";           // "auto", "tsukuba", "middlebury2003"
  int reference = -1;                    // view index with ground truth; -1: the first one found
  double disparity_scale = 0;            // > 0: per-step disparity = value / this (8-bit files only)
};

// Reads the views' list and the reference's ground truth; checks that every view exists and has the
// ground truth's size. Throws igev::DataError naming the folder or file on anything missing or
// inconsistent.
MultiBaselineSet ReadMultiBaselineSet(const std::string& dir, const MultiBaselineOptions& options = {});

}  // namespace igev::io
