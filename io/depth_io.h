// Depth / normal / disparity maps as cv::Mat of float (CV_32FC1 or CV_32FC3), row 0 = top.
//
// PFM: header line "PF" (3 channels) or "Pf" (1 channel), line "W H", line "scale" (negative =
// little-endian), then float32 rows stored BOTTOM row first (we flip on read and write).
// COLMAP dense array (.bin, src/colmap/mvs/mat.cc): ASCII "W&H&C&" then little-endian float32 in planar
// order data[c*W*H + row*W + col]. Depth <= 0 means invalid; normals are unit vectors in the camera frame.
#pragma once

#include <iosfwd>
#include <string>

#include <opencv2/core.hpp>

namespace igev::io {

cv::Mat ReadPfm(const std::string& path);
cv::Mat ReadPfm(std::istream& in, const std::string& source);
void WritePfm(const std::string& path, const cv::Mat& map);  // atomic; CV_32FC1 or CV_32FC3
void WritePfm(std::ostream& out, const cv::Mat& map);

cv::Mat ReadColmapArray(const std::string& path);
cv::Mat ReadColmapArray(std::istream& in, const std::string& source);
void WriteColmapArray(const std::string& path, const cv::Mat& map);  // atomic
void WriteColmapArray(std::ostream& out, const cv::Mat& map);

// Reads either format by extension (.pfm or .bin).
cv::Mat ReadFloatMap(const std::string& path);

}  // namespace igev::io
