// Images through OpenCV, with errors that name the file. Colour images are returned in RGB order
// (not OpenCV's BGR) because every network and format here is RGB.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace igev::io {

// 8-bit RGB (CV_8UC3). Grayscale inputs are replicated to 3 channels, alpha dropped (as PIL's
// convert('RGB') in the authors' loaders). Throws DataError if unreadable.
cv::Mat ReadImageRgb(const std::string& path);
// 8-bit single channel (CV_8UC1); palette PNGs are expanded.
cv::Mat ReadImageGray(const std::string& path);
// 16-bit single channel (CV_16UC1), e.g. KITTI disparity (value = d * 256); throws if not 16-bit.
cv::Mat ReadImage16(const std::string& path);
// Size of an image without decoding all of it where the format allows.
cv::Size ReadImageSize(const std::string& path);
// A regular file with an image extension this project and COLMAP read (png, jpg/jpeg, ppm, pgm,
// bmp, tif/tiff, webp; any case).
bool IsImageFile(const std::string& path);

// Writes atomically; format by extension. `rgb` images (CV_8UC3) are converted to BGR for OpenCV.
void WriteImageRgb(const std::string& path, const cv::Mat& rgb);
// Writes CV_8UC1 or CV_16UC1 as is (PNG for 16-bit).
void WriteImageRaw(const std::string& path, const cv::Mat& image);

// Colourised preview of a float map (turbo colormap) between lo and hi (or robust percentiles of the
// valid values when lo >= hi); invalid (non-finite or <= 0 when invalid_nonpositive) pixels are black.
cv::Mat ColorizeMap(const cv::Mat& map, float lo = 0, float hi = 0, bool invalid_nonpositive = true);

}  // namespace igev::io
