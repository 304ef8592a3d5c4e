#include "fusion/cloud_render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "fusion/fusion_input.h"
#include "io/base/check.h"
#include "io/base/logging.h"
#include "io/image_io.h"

namespace igev::fusion {

void CloudRenderOptions::Check() const {
  THROW_CHECK_GE(max_size, 16) << "CloudRenderOptions.max_size";
  THROW_CHECK_LE(point_radius, 16) << "CloudRenderOptions.point_radius";
  THROW_CHECK(shading >= 0 && shading <= 1) << "CloudRenderOptions.shading must be in [0, 1], got " << shading;
  THROW_CHECK_GE(num_views, 1) << "CloudRenderOptions.num_views";
}

namespace {

struct Projected {
  int u, v;
  float z;
  size_t index;
};

}  // namespace

cv::Mat RenderPointCloud(const io::PointCloud& cloud, const Eigen::Matrix3d& K, const Eigen::Matrix4d& world_to_cam,
                         int width, int height, const CloudRenderOptions& options) {
  options.Check();
  THROW_CHECK(width > 0 && height > 0) << "RenderPointCloud: image size " << width << "x" << height;
  const Eigen::Matrix3f R = world_to_cam.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = world_to_cam.topRightCorner<3, 1>().cast<float>();
  const float fx = static_cast<float>(K(0, 0)), fy = static_cast<float>(K(1, 1));
  const float cx = static_cast<float>(K(0, 2)), cy = static_cast<float>(K(1, 2)), skew = static_cast<float>(K(0, 1));

  std::vector<Projected> visible;
  visible.reserve(cloud.size() / 2);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = R * cloud.points[i] + t;
    if (!(p.z() > 0)) continue;
    const float u = (fx * p.x() + skew * p.y()) / p.z() + cx, v = fy * p.y() / p.z() + cy;
    if (!(u >= 0 && v >= 0 && u < width && v < height)) continue;
    visible.push_back({static_cast<int>(u), static_cast<int>(v), p.z(), i});
  }
  // Splat size from the density: about one point per pixel needs no growing; sparser clouds get
  // bigger squares so that a surface reads as a surface.
  int radius = options.point_radius;
  if (radius < 0) {
    const double pixels_per_point = static_cast<double>(width) * height / std::max<size_t>(1, visible.size());
    radius = std::clamp(static_cast<int>(std::lround(0.5 * std::sqrt(pixels_per_point) - 0.5)), 1, 3);
  }

  cv::Mat depth(height, width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat index(height, width, CV_32S, cv::Scalar(-1));
  for (size_t k = 0; k < visible.size(); ++k) {
    const Projected& q = visible[k];
    for (int y = std::max(0, q.v - radius); y <= std::min(height - 1, q.v + radius); ++y) {
      float* d = depth.ptr<float>(y);
      int* id = index.ptr<int>(y);
      for (int x = std::max(0, q.u - radius); x <= std::min(width - 1, q.u + radius); ++x) {
        if (q.z < d[x]) {
          d[x] = q.z;
          id[x] = static_cast<int>(k);
        }
      }
    }
  }

  const bool shade = options.shading > 0 && cloud.HasNormals();
  const Eigen::Matrix3f Kinv = K.inverse().cast<float>();
  cv::Mat image(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    const int* id = index.ptr<int>(y);
    cv::Vec3b* out = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < width; ++x) {
      if (id[x] < 0) {
        out[x] = cv::Vec3b(options.background[0], options.background[1], options.background[2]);
        continue;
      }
      const size_t i = visible[static_cast<size_t>(id[x])].index;
      Eigen::Vector3f rgb = cloud.HasColors() ? Eigen::Vector3f(cloud.colors[i][0], cloud.colors[i][1], cloud.colors[i][2])
                                              : Eigen::Vector3f(170, 170, 170);
      if (shade) {
        const Eigen::Vector3f ray = (Kinv * Eigen::Vector3f(x + 0.5f, y + 0.5f, 1.f)).normalized();
        const Eigen::Vector3f n = R * cloud.normals[i];
        const float lambert = std::abs(n.dot(ray)) / std::max(1e-6f, n.norm());
        rgb *= static_cast<float>(1.0 - options.shading + options.shading * lambert);
      }
      for (int c = 0; c < 3; ++c) out[x][c] = cv::saturate_cast<uint8_t>(rgb[c]);
    }
  }
  return image;
}

cv::Mat RenderCloudFromViews(const io::PointCloud& cloud, const std::vector<FusionView>& views,
                             const CloudRenderOptions& options) {
  options.Check();
  THROW_CHECK(!views.empty()) << "RenderCloudFromViews: no views";
  const int count = std::min<int>(options.num_views, static_cast<int>(views.size()));
  std::vector<cv::Mat> tiles;
  for (int k = 0; k < count; ++k) {
    const FusionView& view = views[static_cast<size_t>(k) * views.size() / count];
    int width = view.camera_width, height = view.camera_height;
    if (width <= 0 || height <= 0) {
      try {
        const cv::Size size = io::ReadImageSize(view.image_path);
        width = size.width;
        height = size.height;
      } catch (const Error& e) {
        LOG_WARNING << "preview: view " << view.name << " skipped (" << e.what() << ")";
        continue;
      }
    }
    const double scale = static_cast<double>(options.max_size) / std::max(width, height);
    Eigen::Matrix3d K = view.camera.intrinsic;
    K.row(0) *= scale;
    K.row(1) *= scale;
    const int w = std::max(1, static_cast<int>(std::lround(width * scale)));
    const int h = std::max(1, static_cast<int>(std::lround(height * scale)));
    tiles.push_back(RenderPointCloud(cloud, K, view.camera.extrinsic, w, h, options));
  }
  THROW_CHECK(!tiles.empty()) << "RenderCloudFromViews: no view with a known image size";
  // Same height for hconcat, a thin grey separator between the views.
  const int height = tiles.front().rows;
  cv::Mat row;
  for (cv::Mat& tile : tiles) {
    if (tile.rows != height) {
      cv::resize(tile, tile, cv::Size(std::max(1, tile.cols * height / tile.rows), height), 0, 0, cv::INTER_AREA);
    }
    if (row.empty()) {
      row = tile;
      continue;
    }
    const cv::Mat separator(height, 4, CV_8UC3, cv::Scalar(128, 128, 128));
    cv::hconcat(std::vector<cv::Mat>{row, separator, tile}, row);
  }
  return row;
}

void WriteCloudPreview(const std::string& path, const io::PointCloud& cloud, const std::vector<FusionView>& views,
                       const CloudRenderOptions& options) {
  io::WriteImageRgb(path, RenderCloudFromViews(cloud, views, options));
}

}  // namespace igev::fusion
