#include "mvs/pipeline/depth_outputs.h"

#include <Eigen/Geometry>

#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <filesystem>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"

namespace igev::mvs {

std::string ViewStem(const std::string& image_name) {
  std::string stem = image_name;
  const size_t dot = stem.find_last_of('.');
  const size_t slash = stem.find_last_of('/');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) stem = stem.substr(0, dot);
  std::replace(stem.begin(), stem.end(), '/', '_');
  return stem;
}

int RemoveStaleTemporaries(const std::string& out_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(out_dir, ec)) return 0;
  int removed = 0;
  for (fs::recursive_directory_iterator it(out_dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    const std::string name = it->path().filename().string();
    const size_t tmp = name.find(".tmp.");
    if (tmp == std::string::npos) continue;
    const std::string rest = name.substr(tmp + 5);  // "<pid>.<n><ext>"
    const size_t dot = rest.find('.');
    if (dot == 0 || dot == std::string::npos || rest.find_first_not_of("0123456789") != dot) continue;
    const long pid = std::stol(rest.substr(0, dot));
    if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)) {
      std::error_code remove_ec;
      if (fs::remove(it->path(), remove_ec)) {
        LOG_INFO << "Removed " << it->path().string() << ", left by an interrupted run";
        ++removed;
      }
    }
  }
  return removed;
}

ViewOutputPaths MakeViewOutputPaths(const std::string& out_dir, const std::string& image_name) {
  const std::string stem = ViewStem(image_name);
  ViewOutputPaths p;
  p.depth_pfm = JoinPath(out_dir, "depth_maps/" + stem + ".pfm");
  p.confidence_pfm = JoinPath(out_dir, "confidence_maps/" + stem + ".pfm");
  p.normal_pfm = JoinPath(out_dir, "normal_maps/" + stem + ".pfm");
  p.cam_txt = JoinPath(out_dir, "cams/" + stem + "_cam.txt");
  p.depth_png = JoinPath(out_dir, "previews/" + stem + "_depth.png");
  p.confidence_png = JoinPath(out_dir, "previews/" + stem + "_confidence.png");
  p.colmap_depth_bin = JoinPath(out_dir, "stereo/depth_maps/" + image_name + ".geometric.bin");
  p.colmap_normal_bin = JoinPath(out_dir, "stereo/normal_maps/" + image_name + ".geometric.bin");
  return p;
}

cv::Mat NormalsFromDepth(const cv::Mat& depth, const Eigen::Matrix3d& K, double max_relative_jump) {
  THROW_CHECK(depth.type() == CV_32FC1) << "depth must be CV_32FC1";
  const int h = depth.rows, w = depth.cols;
  cv::Mat normals(h, w, CV_32FC3, cv::Scalar(0, 0, 0));
  const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
  const auto point = [&](int x, int y) {
    const double d = depth.at<float>(y, x);
    return Eigen::Vector3d((x - cx) / fx * d, (y - cy) / fy * d, d);
  };
  const auto valid = [&](int x, int y, double d0) {
    const float d = depth.at<float>(y, x);
    return d > 0 && std::isfinite(d) && std::abs(d - d0) <= max_relative_jump * d0;
  };
  for (int y = 1; y + 1 < h; ++y) {
    for (int x = 1; x + 1 < w; ++x) {
      const double d0 = depth.at<float>(y, x);
      if (!(d0 > 0) || !std::isfinite(d0)) continue;
      if (!valid(x - 1, y, d0) || !valid(x + 1, y, d0) || !valid(x, y - 1, d0) || !valid(x, y + 1, d0)) continue;
      const Eigen::Vector3d dx = point(x + 1, y) - point(x - 1, y);
      const Eigen::Vector3d dy = point(x, y + 1) - point(x, y - 1);
      Eigen::Vector3d n = dx.cross(dy);
      const double len = n.norm();
      if (!(len > 0)) continue;
      n /= len;
      if (n.dot(point(x, y)) > 0) n = -n;  // face the camera
      normals.at<cv::Vec3f>(y, x) = cv::Vec3f(static_cast<float>(n.x()), static_cast<float>(n.y()),
                                              static_cast<float>(n.z()));
    }
  }
  return normals;
}

void WriteViewOutputs(const ViewOutputPaths& paths, const cv::Mat& depth, const cv::Mat& confidence,
                      const Eigen::Matrix3d& K, const Eigen::Matrix4d& world_to_cam, double depth_min,
                      double depth_max) {
  for (const std::string* p : {&paths.depth_pfm, &paths.confidence_pfm, &paths.normal_pfm, &paths.cam_txt,
                               &paths.depth_png, &paths.colmap_depth_bin, &paths.colmap_normal_bin}) {
    CreateDirs(std::filesystem::path(*p).parent_path().string());
  }
  const cv::Mat normals = NormalsFromDepth(depth, K);
  io::WritePfm(paths.confidence_pfm, confidence);
  io::WritePfm(paths.normal_pfm, normals);
  io::WriteColmapArray(paths.colmap_depth_bin, depth);
  io::WriteColmapArray(paths.colmap_normal_bin, normals);
  io::MvsnetCamera cam;
  cam.extrinsic = world_to_cam;
  cam.intrinsic = K;
  cam.depth_tokens = {depth_min, depth_max};
  io::WriteMvsnetCamera(paths.cam_txt, cam);
  io::WriteImageRgb(paths.depth_png, io::ColorizeMap(depth, static_cast<float>(depth_min),
                                                     static_cast<float>(depth_max)));
  io::WriteImageRgb(paths.confidence_png, io::ColorizeMap(confidence, 0.f, 1.f, false));
  io::WritePfm(paths.depth_pfm, depth);  // last: marks the view as done
}

}  // namespace igev::mvs
