#include "io/stereo_resample.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"

namespace igev::io {

cv::Size ScaledImageSize(cv::Size size, double scale) {
  THROW_CHECK(scale > 0) << "resampling scale must be > 0, got " << scale;
  return {std::max(1, static_cast<int>(std::lround(size.width * scale))),
          std::max(1, static_cast<int>(std::lround(size.height * scale)))};
}

void ResizeStereoPair(const cv::Mat& left, const cv::Mat& right, double scale, cv::Mat* scaled_left,
                      cv::Mat* scaled_right) {
  THROW_CHECK(left.size() == right.size()) << "ResizeStereoPair: left " << left.cols << "x" << left.rows
                                           << " and right " << right.cols << "x" << right.rows << " differ";
  const cv::Size size = ScaledImageSize(left.size(), scale);
  cv::resize(left, *scaled_left, size, 0, 0, cv::INTER_LINEAR);
  cv::resize(right, *scaled_right, size, 0, 0, cv::INTER_LINEAR);
}

cv::Mat ResizeDisparity(const cv::Mat& disparity, cv::Size size) {
  THROW_CHECK(disparity.type() == CV_32FC1 && !disparity.empty()) << "ResizeDisparity: expects a CV_32FC1 map";
  THROW_CHECK(size.width > 0 && size.height > 0) << "ResizeDisparity: empty target size";
  cv::Mat resized;
  cv::resize(disparity, resized, size, 0, 0, cv::INTER_LINEAR);
  resized *= static_cast<double>(size.width) / disparity.cols;
  return resized;
}

}  // namespace igev::io
