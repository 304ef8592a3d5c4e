// Running a stereo matcher at another resolution than its input (igev_stereo --scale,
// igev_eval_stereo --scale / --sgbm-scale): the pair is resized by a factor, matched, and the
// disparity brought back to the input's size. Shared so that IGEV-Stereo and SGBM resample alike.
#pragma once

#include <opencv2/core.hpp>

namespace igev::io {

// The size of an image resized by `scale` (> 0): each side rounded, at least 1.
cv::Size ScaledImageSize(cv::Size size, double scale);

// A pair resized to ScaledImageSize (bilinear). Throws igev::Error for a scale <= 0 or images of
// different sizes.
void ResizeStereoPair(const cv::Mat& left, const cv::Mat& right, double scale, cv::Mat* scaled_left,
                      cv::Mat* scaled_right);

// A CV_32FC1 disparity map resized to `size` (bilinear), its values multiplied by
// size.width / disparity.cols: disparities are horizontal distances, so they scale with the width
// ratio actually used (not the requested factor, which rounding changes). A non-finite value
// spreads to the pixels interpolated from it.
cv::Mat ResizeDisparity(const cv::Mat& disparity, cv::Size size);

}  // namespace igev::io
