// Rectified stereo geometry: the Middlebury calib.txt reader and disparity → depth / point cloud.
// No LibTorch.
//
// Middlebury 2014 / ETH3D calib.txt: read by io/middlebury_calib.h (the format is documented there).
// Depth of a left pixel with disparity d: Z = baseline·f / (d + doffs), in baseline units.
#pragma once

#include <iosfwd>
#include <string>

#include <opencv2/core.hpp>

#include "io/point_cloud.h"

namespace igev::stereo {

struct StereoCalibration {
  double fx = 0, fy = 0;   // focal lengths of the left camera, pixels
  double cx = 0, cy = 0;   // principal point of the left camera, pixels
  double baseline = 0;     // > 0, output depth unit
  double doffs = 0;        // added to the disparity before dividing
  int width = 0, height = 0;  // image size the calibration is for (0 = unknown, not checked)

  // Throws igev::Error unless fx, fy, baseline > 0 and every value is finite.
  void Check() const;
};

// The stereo geometry of a Middlebury calib.txt (io/middlebury_calib.h). Throws igev::DataError naming the file for a missing file, a
// missing or malformed cam0 / baseline, or non-positive focal length / baseline.
StereoCalibration ReadStereoCalibration(const std::string& path);
StereoCalibration ReadStereoCalibration(std::istream& in, const std::string& source);

// Z = baseline·fx / (d + doffs) per pixel (CV_32FC1); 0 where d is not finite or d + doffs <= 0.
cv::Mat DisparityToDepth(const cv::Mat& disparity, const StereoCalibration& calib);

// Back-projects every pixel with depth > 0 through the left camera (X = (x − cx)·Z/fx,
// Y = (y − cy)·Z/fy, in the left camera frame: x right, y down, z forward), coloured from `rgb`
// (CV_8UC3 of the same size, may be empty). Pixels with depth <= 0 (invalid) are left out.
io::PointCloud DepthToPointCloud(const cv::Mat& depth, const cv::Mat& rgb, const StereoCalibration& calib);

}  // namespace igev::stereo
