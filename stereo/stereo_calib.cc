#include "stereo/stereo_calib.h"

#include <cmath>
#include <fstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/middlebury_calib.h"

namespace igev::stereo {

void StereoCalibration::Check() const {
  THROW_CHECK(std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy) &&
              std::isfinite(baseline) && std::isfinite(doffs))
      << "stereo calibration has non-finite values";
  THROW_CHECK(fx > 0 && fy > 0) << "stereo calibration: focal length must be positive, got " << fx << ", " << fy;
  THROW_CHECK_GT(baseline, 0) << "stereo calibration: baseline must be positive";
  THROW_CHECK(width >= 0 && height >= 0) << "stereo calibration: negative size";
}

StereoCalibration ReadStereoCalibration(std::istream& in, const std::string& source) {
  const io::MiddleburyCalib file = io::ReadMiddleburyCalib(in, source);
  StereoCalibration calib;
  calib.fx = file.cam0[0];
  calib.cx = file.cam0[2];
  calib.fy = file.cam0[4];
  calib.cy = file.cam0[5];
  calib.baseline = file.baseline;
  calib.doffs = file.doffs;
  calib.width = file.width;
  calib.height = file.height;
  try {
    calib.Check();
  } catch (const Error& e) {
    THROW_DATA_ERROR(source) << e.what();
  }
  return calib;
}

StereoCalibration ReadStereoCalibration(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadStereoCalibration(in, path);
}

cv::Mat DisparityToDepth(const cv::Mat& disparity, const StereoCalibration& calib) {
  THROW_CHECK(disparity.type() == CV_32FC1) << "DisparityToDepth expects CV_32FC1";
  calib.Check();
  cv::Mat depth(disparity.size(), CV_32FC1);
  const double bf = calib.baseline * calib.fx;
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    float* z = depth.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      const double denom = static_cast<double>(d[x]) + calib.doffs;
      z[x] = (std::isfinite(d[x]) && denom > 0) ? static_cast<float>(bf / denom) : 0.f;
    }
  }
  return depth;
}

io::PointCloud DepthToPointCloud(const cv::Mat& depth, const cv::Mat& rgb, const StereoCalibration& calib) {
  THROW_CHECK(depth.type() == CV_32FC1) << "DepthToPointCloud expects a CV_32FC1 depth map";
  THROW_CHECK(rgb.empty() || (rgb.type() == CV_8UC3 && rgb.size() == depth.size()))
      << "DepthToPointCloud: colours must be CV_8UC3 of the depth map's size";
  calib.Check();
  io::PointCloud cloud;
  for (int y = 0; y < depth.rows; ++y) {
    const float* z = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x) {
      if (!(z[x] > 0) || !std::isfinite(z[x])) continue;
      const double zz = z[x];
      cloud.points.emplace_back(static_cast<float>((x - calib.cx) * zz / calib.fx),
                                static_cast<float>((y - calib.cy) * zz / calib.fy), static_cast<float>(zz));
      if (!rgb.empty()) {
        const cv::Vec3b c = rgb.at<cv::Vec3b>(y, x);
        cloud.colors.push_back({c[0], c[1], c[2]});
      }
    }
  }
  return cloud;
}

}  // namespace igev::stereo
