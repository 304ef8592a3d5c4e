#include "fusion/point_normals.h"

#include <Eigen/Geometry>
#include <cmath>

#include "io/base/check.h"

namespace igev::fusion {

std::vector<Eigen::Vector3d> EstimateDepthMapNormals(const cv::Mat& depth, const cv::Mat& mask,
                                                     const FusionCamera& camera, double max_depth_jump) {
  THROW_CHECK(depth.type() == CV_64FC1 && mask.type() == CV_8UC1 && depth.size() == mask.size());
  const int width = depth.cols, height = depth.rows;
  const Eigen::Matrix3d& Ki = camera.K_inv;
  const Eigen::Matrix3d R_world_from_cam = camera.world_from_cam.topLeftCorner<3, 3>();
  auto point = [&](int x, int y) -> Eigen::Vector3d {
    return Ki * Eigen::Vector3d(x, y, 1.0) * depth.at<double>(y, x);
  };
  auto usable = [&](int x, int y, double d) {
    if (x < 0 || y < 0 || x >= width || y >= height || !mask.at<uint8_t>(y, x)) return false;
    return std::abs(depth.at<double>(y, x) - d) <= max_depth_jump * d;
  };
  // Tangent along one axis from the usable neighbours (central difference, else one-sided).
  auto tangent = [&](int x, int y, int dx, int dy, double d, const Eigen::Vector3d& p, Eigen::Vector3d* t) {
    const bool plus = usable(x + dx, y + dy, d);
    const bool minus = usable(x - dx, y - dy, d);
    if (plus && minus) {
      *t = point(x + dx, y + dy) - point(x - dx, y - dy);
    } else if (plus) {
      *t = point(x + dx, y + dy) - p;
    } else if (minus) {
      *t = p - point(x - dx, y - dy);
    } else {
      return false;
    }
    return true;
  };

  std::vector<Eigen::Vector3d> normals;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const double d = depth.at<double>(y, x);
      const Eigen::Vector3d p = point(x, y);
      const Eigen::Vector3d to_camera = -p.normalized();
      Eigen::Vector3d n = to_camera;
      Eigen::Vector3d tx, ty;
      if (tangent(x, y, 1, 0, d, p, &tx) && tangent(x, y, 0, 1, d, p, &ty)) {
        const Eigen::Vector3d c = tx.cross(ty);
        const double norm = c.norm();
        if (norm > 0 && std::isfinite(norm)) n = c / norm;
        if (n.dot(to_camera) < 0) n = -n;
      }
      normals.push_back((R_world_from_cam * n).normalized());
    }
  }
  return normals;
}

}  // namespace igev::fusion
