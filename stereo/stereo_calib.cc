#include "stereo/stereo_calib.h"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "io/base/check.h"
#include "io/base/file_util.h"

namespace igev::stereo {

void StereoCalibration::Check() const {
  THROW_CHECK(std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy) &&
              std::isfinite(baseline) && std::isfinite(doffs))
      << "stereo calibration has non-finite values";
  THROW_CHECK(fx > 0 && fy > 0) << "stereo calibration: focal length must be positive, got " << fx << ", " << fy;
  THROW_CHECK_GT(baseline, 0) << "stereo calibration: baseline must be positive";
  THROW_CHECK(width >= 0 && height >= 0) << "stereo calibration: negative size";
}

namespace {

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

double ParseNumber(const std::string& text, const std::string& key, const std::string& source) {
  std::istringstream in(text);
  double v = 0;
  std::string rest;
  if (!(in >> v) || (in >> rest)) THROW_DATA_ERROR(source) << "malformed value for '" << key << "': '" << text << "'";
  return v;
}

// "[f 0 cx; 0 f cy; 0 0 1]" → 9 numbers, row-major.
std::vector<double> ParseMatrix(const std::string& text, const std::string& key, const std::string& source) {
  std::string t = Trim(text);
  if (t.size() < 2 || t.front() != '[' || t.back() != ']') {
    THROW_DATA_ERROR(source) << "'" << key << "' must be a bracketed 3x3 matrix, got '" << text << "'";
  }
  t = t.substr(1, t.size() - 2);
  for (char& c : t) {
    if (c == ';' || c == ',') c = ' ';
  }
  std::istringstream in(t);
  std::vector<double> values;
  double v;
  while (in >> v) values.push_back(v);
  if (!in.eof() || values.size() != 9) {
    THROW_DATA_ERROR(source) << "'" << key << "' must hold 9 numbers, got '" << text << "'";
  }
  return values;
}

}  // namespace

StereoCalibration ReadMiddleburyCalib(std::istream& in, const std::string& source) {
  std::map<std::string, std::string> entries;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    line = Trim(line);
    if (line.empty() || line[0] == '#') continue;
    const size_t eq = line.find('=');
    if (eq == std::string::npos) THROW_DATA_ERROR(source) << "line " << line_no << ": expected key=value, got '" << line << "'";
    entries[Trim(line.substr(0, eq))] = Trim(line.substr(eq + 1));
  }
  if (!entries.count("cam0")) THROW_DATA_ERROR(source) << "no cam0 entry (not a Middlebury calib.txt?)";
  if (!entries.count("baseline")) THROW_DATA_ERROR(source) << "no baseline entry";
  const std::vector<double> k = ParseMatrix(entries["cam0"], "cam0", source);
  StereoCalibration calib;
  calib.fx = k[0];
  calib.cx = k[2];
  calib.fy = k[4];
  calib.cy = k[5];
  calib.baseline = ParseNumber(entries["baseline"], "baseline", source);
  if (entries.count("doffs")) calib.doffs = ParseNumber(entries["doffs"], "doffs", source);
  if (entries.count("width")) calib.width = static_cast<int>(ParseNumber(entries["width"], "width", source));
  if (entries.count("height")) calib.height = static_cast<int>(ParseNumber(entries["height"], "height", source));
  try {
    calib.Check();
  } catch (const Error& e) {
    THROW_DATA_ERROR(source) << e.what();
  }
  return calib;
}

StereoCalibration ReadMiddleburyCalib(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadMiddleburyCalib(in, path);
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
