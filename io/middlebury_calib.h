// Middlebury 2014 / ETH3D two-view calib.txt: one key=value per line, any order, unknown keys and
// '#' comment lines ignored.
//   cam0=[f 0 cx0; 0 f cy; 0 0 1]  left intrinsics (3x3, rows separated by ';'), pixels   (required)
//   cam1=[...]                     right intrinsics
//   doffs     cx1 - cx0, pixels (depth = baseline * f / (d + doffs))
//   baseline  camera baseline (mm in Middlebury)                                           (required)
//   width, height  image size the calibration is for
//   ndisp     a bound on the disparity levels (ETH3D writes the image width here)
//   isint, vmin, vmax, dyavg, dymax   (Middlebury only)
// The one reader of this format: the stereo app (stereo/stereo_calib.h) and the benchmark readers
// (io/stereo_datasets.h ReadBenchmarkCalib, which also requires width, height and ndisp) both go
// through it.
#pragma once

#include <iosfwd>
#include <string>

namespace igev::io {

struct MiddleburyCalib {
  double cam0[9] = {0};
  double cam1[9] = {0};
  bool has_cam1 = false;
  double doffs = 0;
  double baseline = 0;
  int width = 0, height = 0;  // 0 = not in the file
  int ndisp = 0;              // 0 = not in the file
  int isint = 0;
  double vmin = 0, vmax = 0, dyavg = 0, dymax = 0;
};

// Throws igev::DataError naming the file for a missing file, a line without '=', a malformed
// cam0 / cam1 matrix or number, a missing cam0 or baseline, a non-positive focal length or
// baseline, and a width / height / ndisp that is present but not a positive integer.
MiddleburyCalib ReadMiddleburyCalib(const std::string& path);
MiddleburyCalib ReadMiddleburyCalib(std::istream& in, const std::string& source);

}  // namespace igev::io
