#include "stereo/stereo_runner.h"

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/point_cloud.h"
#include "stereo/stereo_calib.h"

namespace igev::stereo {
namespace fs = std::filesystem;

void StereoRunOptions::Check() const {
  THROW_CHECK(!left.empty() && !right.empty()) << "both a left and a right input are needed";
  THROW_CHECK(!output_dir.empty()) << "no output folder given";
  THROW_CHECK(std::isfinite(focal) && std::isfinite(baseline) && std::isfinite(doffs)) << "non-finite calibration";
  THROW_CHECK((focal > 0) == (baseline > 0)) << "--focal and --baseline go together (both > 0)";
  THROW_CHECK(focal >= 0 && baseline >= 0) << "focal length and baseline must be positive";
  THROW_CHECK(calib.empty() || focal == 0) << "give either a calib.txt or --focal/--baseline, not both";
  THROW_CHECK(write_pfm || write_png16 || write_color || write_depth || write_cloud) << "no output selected";
  matcher.Check();
}

namespace {

bool HasGlobChars(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

std::vector<std::string> Glob(const std::string& pattern) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> out;
  if (rc == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  }
  globfree(&g);
  if (rc != 0 && rc != GLOB_NOMATCH) THROW_DATA_ERROR(pattern) << "cannot expand the pattern";
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> ListImages(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (io::IsImageFile(entry.path().string())) out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Output names: the file stem, prefixed by as many parent folders as make all names unique.
void AssignNames(std::vector<StereoPairPaths>* pairs) {
  for (int depth = 1; depth <= 16; ++depth) {
    std::set<std::string> seen;
    bool unique = true;
    for (StereoPairPaths& pair : *pairs) {
      fs::path p = fs::absolute(pair.left).lexically_normal();
      std::string name = p.stem().string();
      p = p.parent_path();
      for (int k = 1; k < depth && !p.empty() && p.has_filename(); ++k) {
        name = p.filename().string() + "_" + name;
        p = p.parent_path();
      }
      pair.name = name;
      unique = seen.insert(name).second && unique;
    }
    if (unique) return;
  }
  // Same left file twice: number them.
  for (size_t i = 0; i < pairs->size(); ++i) (*pairs)[i].name += "_" + std::to_string(i);
}

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

}  // namespace

std::vector<StereoPairPaths> FindStereoPairs(const std::string& left, const std::string& right) {
  std::vector<StereoPairPaths> pairs;
  if (DirExists(left) || DirExists(right)) {
    if (!DirExists(left)) THROW_DATA_ERROR(left) << "is not a folder but the right input " << right << " is";
    if (!DirExists(right)) THROW_DATA_ERROR(right) << "is not a folder but the left input " << left << " is";
    std::map<std::string, std::string> right_by_name;
    for (const std::string& r : ListImages(right)) right_by_name[fs::path(r).filename().string()] = r;
    std::vector<std::string> unpaired;
    for (const std::string& l : ListImages(left)) {
      const auto it = right_by_name.find(fs::path(l).filename().string());
      if (it == right_by_name.end()) {
        unpaired.push_back(fs::path(l).filename().string());
        continue;
      }
      pairs.push_back({l, it->second, ""});
    }
    if (!unpaired.empty()) {
      std::string list;
      for (size_t i = 0; i < unpaired.size() && i < 5; ++i) list += (i ? ", " : "") + unpaired[i];
      THROW_DATA_ERROR(right) << "has no image named like " << unpaired.size() << " image(s) of " << left << " (" << list
                              << (unpaired.size() > 5 ? ", ..." : "") << ")";
    }
    if (pairs.empty()) THROW_DATA_ERROR(left) << "contains no image files";
  } else if (HasGlobChars(left) || HasGlobChars(right)) {
    const std::vector<std::string> ls = Glob(left), rs = Glob(right);
    if (ls.empty()) THROW_DATA_ERROR(left) << "matches no file";
    if (rs.empty()) THROW_DATA_ERROR(right) << "matches no file";
    if (ls.size() != rs.size()) {
      THROW_DATA_ERROR(right) << "matches " << rs.size() << " files but the left pattern " << left << " matches "
                              << ls.size();
    }
    for (size_t i = 0; i < ls.size(); ++i) pairs.push_back({ls[i], rs[i], ""});
  } else {
    pairs.push_back({left, right, ""});
  }
  AssignNames(&pairs);
  return pairs;
}

cv::Mat EncodeDisparityPng16(const cv::Mat& disparity) {
  THROW_CHECK(disparity.type() == CV_32FC1) << "EncodeDisparityPng16 expects CV_32FC1";
  cv::Mat out(disparity.size(), CV_16UC1);
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      const double v = std::isfinite(d[x]) && d[x] > 0 ? std::round(static_cast<double>(d[x]) * 256.0) : 0.0;
      o[x] = static_cast<uint16_t>(std::clamp(v, 0.0, 65535.0));
    }
  }
  return out;
}

std::vector<StereoPairResult> RunStereo(const StereoRunOptions& options) {
  options.Check();
  const std::vector<StereoPairPaths> pairs = FindStereoPairs(options.left, options.right);

  // Validate every input before anything is written: images, sizes, calibration.
  std::vector<std::optional<StereoCalibration>> calibs(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    const StereoPairImages images = ReadStereoPair(pairs[i].left, pairs[i].right);
    std::optional<StereoCalibration> calib;
    std::string calib_source;
    if (!options.calib.empty()) {
      calib_source = options.calib == "auto" ? (fs::path(pairs[i].left).parent_path() / "calib.txt").string() : options.calib;
      calib = ReadStereoCalibration(calib_source);
    } else if (options.focal > 0) {
      StereoCalibration c;
      c.fx = c.fy = options.focal;
      c.baseline = options.baseline;
      c.doffs = options.doffs;
      c.cx = options.cx >= 0 ? options.cx : (images.left_rgb.cols - 1) / 2.0;
      c.cy = options.cy >= 0 ? options.cy : (images.left_rgb.rows - 1) / 2.0;
      calib = c;
      calib_source = "--focal/--baseline";
    }
    if (calib && calib->width > 0 && calib->height > 0 &&
        (calib->width != images.left_rgb.cols || calib->height != images.left_rgb.rows)) {
      THROW_DATA_ERROR(calib_source) << "is for " << calib->width << "x" << calib->height << " images but "
                                     << pairs[i].left << " is " << images.left_rgb.cols << "x" << images.left_rgb.rows;
    }
    calibs[i] = calib;
  }
  // Weights next (a missing or wrong checkpoint fails before any output).
  StereoMatcher matcher(options.matcher);
  CreateDirs(options.output_dir);

  std::vector<StereoPairResult> results;
  ProgressReporter progress("stereo", static_cast<int>(pairs.size()));
  for (size_t i = 0; i < pairs.size(); ++i) {
    const StereoPairPaths& pair = pairs[i];
    const StereoPairImages images = ReadStereoPair(pair.left, pair.right);
    const cv::Mat disparity = matcher.Match(images.left_rgb, images.right_rgb);
    StereoPairResult result;
    result.name = pair.name;
    result.width = disparity.cols;
    result.height = disparity.rows;
    result.seconds = matcher.last_seconds();
    cv::minMaxLoc(disparity, &result.min_disparity, &result.max_disparity);
    result.mean_disparity = cv::mean(disparity)[0];
    auto out_path = [&](const std::string& suffix) {
      const std::string path = JoinPath(options.output_dir, pair.name + suffix);
      result.outputs.push_back(path);
      return path;
    };
    if (options.write_pfm) io::WritePfm(out_path("_disp.pfm"), disparity);
    if (options.write_png16) io::WriteImageRaw(out_path("_disp.png"), EncodeDisparityPng16(disparity));
    if (options.write_color) io::WriteImageRgb(out_path("_disp_color.png"), io::ColorizeMap(disparity, 0, 0, true));
    if (calibs[i]) {
      const cv::Mat depth = DisparityToDepth(disparity, *calibs[i]);
      if (options.write_depth) io::WritePfm(out_path("_depth.pfm"), depth);
      if (options.write_cloud) {
        io::WritePointCloudPly(out_path("_cloud.ply"), DepthToPointCloud(depth, images.left_rgb, *calibs[i]));
      }
    }
    progress.Step(pair.name + " " + std::to_string(result.width) + "x" + std::to_string(result.height) + " disparity " +
                  Fmt(result.min_disparity) + ".." + Fmt(result.max_disparity) + " (network " + Fmt(result.seconds) +
                  " s)");
    results.push_back(std::move(result));
  }
  return results;
}

}  // namespace igev::stereo
