#include "io/multibaseline.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "io/image_io.h"

namespace igev::io {
namespace {

namespace fs = std::filesystem;

// Both Middlebury layouts store the disparity per step times 16 (tsukuba: scale 16 per step;
// 2003: 4 x the disparity over 4 steps).
constexpr double kMiddleburyStepScale = 16.0;

std::vector<std::string> FileNames(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file()) names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// index -> file name of every name matching `pattern` (group 1 = the index).
std::map<int, std::string> Indexed(const std::vector<std::string>& names, const std::regex& pattern) {
  std::map<int, std::string> out;
  std::smatch m;
  for (const auto& name : names) {
    if (std::regex_match(name, m, pattern)) out.emplace(std::stoi(m[1].str()), name);
  }
  return out;
}

cv::Mat ReadGroundTruth(const std::string& path, double scale) {
  if (LowerExtension(path) == ".pfm") {
    cv::Mat d = ReadPfm(path);
    DATA_CHECK(d.type() == CV_32FC1, path) << "expected a one-channel PFM disparity map";
    d = d.clone();
    d.setTo(0, d != d);  // NaN -> unknown
    d.setTo(0, d == std::numeric_limits<float>::infinity());
    d.setTo(0, d < 0);
    return d;
  }
  const cv::Mat raw = ReadImageGray(path);
  cv::Mat d;
  raw.convertTo(d, CV_32FC1, 1.0 / scale);
  return d;
}

}  // namespace

MultiBaselineSet ReadMultiBaselineSet(const std::string& dir, const MultiBaselineOptions& options) {
  if (!DirExists(dir)) THROW_DATA_ERROR(dir) << "multi-view set folder does not exist";
  THROW_CHECK(options.layout == "auto" || options.layout == "tsukuba" || options.layout == "middlebury2003")
      << "unknown multi-view layout '" << options.layout << "' (auto, tsukuba, middlebury2003)";
  const std::vector<std::string> names = FileNames(dir);
  const auto tsukuba_views = Indexed(names, std::regex(R"(.*\.col(\d+)\.(ppm|png))", std::regex::icase));
  const auto tsukuba_gt = Indexed(names, std::regex(R"(truedisp\..*\.col(\d+)\.(pgm|png))", std::regex::icase));
  const auto mb_views = Indexed(names, std::regex(R"(im(\d+)\.(ppm|png))", std::regex::icase));
  const auto mb_gt = Indexed(names, std::regex(R"(disp(\d+)\.(pgm|png|pfm))", std::regex::icase));

  MultiBaselineSet set;
  set.name = fs::path(dir).lexically_normal().filename().string();
  if (set.name.empty() || set.name == ".") set.name = fs::path(dir).lexically_normal().parent_path().filename().string();
  std::map<int, std::string> views, gts;
  int first_index = 0;
  std::string layout = options.layout;
  if (layout == "auto") layout = !tsukuba_views.empty() ? "tsukuba" : "middlebury2003";
  if (layout == "tsukuba") {
    views = tsukuba_views, gts = tsukuba_gt, first_index = 1;
  } else {
    views = mb_views, gts = mb_gt, first_index = 0;
  }
  set.layout = layout;
  if (views.empty()) {
    THROW_DATA_ERROR(dir) << "no views found (" << layout
                          << " layout: " << (layout == "tsukuba" ? "<stem>.col<k>.ppm" : "im<k>.ppm or im<k>.png") << ")";
  }
  // The views must be numbered without gaps from the layout's first index.
  int expected = first_index;
  for (const auto& [index, name] : views) {
    if (index != expected) {
      THROW_DATA_ERROR(JoinPath(dir, name)) << "view numbers must run without gaps from " << first_index
                                            << "; view " << expected << " is missing";
    }
    set.view_paths.push_back(JoinPath(dir, name));
    ++expected;
  }
  if (gts.empty()) {
    THROW_DATA_ERROR(dir) << "no ground-truth disparity found ("
                          << (layout == "tsukuba" ? "truedisp.<stem>.col<r>.pgm" : "disp<r>.pgm or disp<r>.pfm") << ")";
  }
  int ref = options.reference >= 0 ? options.reference + first_index : gts.begin()->first;
  const auto gt = gts.find(ref);
  if (gt == gts.end()) {
    THROW_DATA_ERROR(dir) << "no ground truth for reference view " << ref - first_index;
  }
  if (ref - first_index >= static_cast<int>(set.view_paths.size())) {
    THROW_DATA_ERROR(JoinPath(dir, gt->second)) << "ground truth for view " << ref << ", which does not exist";
  }
  set.reference = ref - first_index;
  set.gt_path = JoinPath(dir, gt->second);
  const double scale = options.disparity_scale > 0 ? options.disparity_scale : kMiddleburyStepScale;
  set.disparity = ReadGroundTruth(set.gt_path, scale);
  set.image_size = set.disparity.size();
  for (const auto& path : set.view_paths) {
    const cv::Size size = ReadImageSize(path);
    if (size != set.image_size) {
      THROW_DATA_ERROR(path) << "is " << size.width << "x" << size.height << " but the ground truth " << set.gt_path
                             << " is " << set.image_size.width << "x" << set.image_size.height;
    }
  }
  if (set.view_paths.size() < 2) THROW_DATA_ERROR(dir) << "a multi-view set needs at least 2 views";
  return set;
}

}  // namespace igev::io
