// The fusion benchmark's scene (fusion_bench_scene.h): four spheres on a checkered floor, ray-cast
// analytically (no Embree: the scene is four quadrics and a plane).
#include "synthetic/fusion_bench_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "synthetic/camera.h"

namespace igev::synthetic {
namespace {

struct Sphere {
  Eigen::Vector3d center;
  double radius;
  Eigen::Vector3d color;
};

const std::vector<Sphere>& Spheres() {
  static const std::vector<Sphere> spheres = {
      {{0, 0, 0.5}, 0.5, {0.9, 0.3, 0.2}},
      {{0.9, 0.4, 0.3}, 0.3, {0.2, 0.7, 0.3}},
      {{-0.7, -0.8, 0.35}, 0.35, {0.2, 0.3, 0.9}},
      {{-0.6, 0.9, 0.2}, 0.2, {0.8, 0.8, 0.2}},
  };
  return spheres;
}

// Nearest hit of the ray o + s d (s > 0) with the plane and the spheres: distance and colour.
bool Trace(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* s_hit, Eigen::Vector3d* color) {
  double best = std::numeric_limits<double>::infinity();
  if (d.z() < -1e-9) {
    const double s = -o.z() / d.z();
    const Eigen::Vector3d p = o + s * d;
    if (s > 0 && std::abs(p.x()) < 4 && std::abs(p.y()) < 4) {
      best = s;
      // Checker texture with a smooth gradient, so colours vary everywhere.
      const int checker = (static_cast<int>(std::floor(p.x() * 4)) + static_cast<int>(std::floor(p.y() * 4))) & 1;
      *color = Eigen::Vector3d(0.3 + 0.5 * checker, 0.4 + 0.05 * p.x(), 0.5 + 0.05 * p.y());
    }
  }
  for (const Sphere& sphere : Spheres()) {
    const Eigen::Vector3d oc = o - sphere.center;
    const double b = oc.dot(d);
    const double c = oc.squaredNorm() - sphere.radius * sphere.radius;
    const double disc = b * b - c;
    if (disc < 0) continue;
    const double s = -b - std::sqrt(disc);
    if (s > 1e-6 && s < best) {
      best = s;
      const Eigen::Vector3d n = (o + s * d - sphere.center) / sphere.radius;
      *color = sphere.color * (0.6 + 0.4 * std::max(0.0, n.z()));
    }
  }
  *s_hit = best;
  return std::isfinite(best);
}

}  // namespace

void GenerateFusionBenchScene(const FusionBenchSceneOptions& options) {
  CreateDirs(JoinPath(options.dir, "images"));
  CreateDirs(JoinPath(options.dir, "depth"));
  const int n = options.num_views;
  const int rings = 5;
  const double f = 0.9 * options.width;
  Eigen::Matrix3d K;
  K << f, 0, (options.width - 1) / 2.0, 0, f, (options.height - 1) / 2.0, 0, 0, 1;
  std::vector<Eigen::Matrix4d> poses(n);
  std::vector<Eigen::Vector3d> centers(n);
  for (int i = 0; i < n; ++i) {
    // Golden-angle azimuths and interleaved rings: the first N views of any N cover the whole ring
    // evenly, so every count fuses the same scene, only more densely.
    const int ring = i % rings;
    const double azimuth = i * M_PI * (3.0 - std::sqrt(5.0));
    const double elevation = (25.0 + 8.0 * ring) * M_PI / 180.0;
    const double radius = 3.5;
    centers[i] = Eigen::Vector3d(radius * std::cos(elevation) * std::cos(azimuth),
                                 radius * std::cos(elevation) * std::sin(azimuth), radius * std::sin(elevation));
    poses[i] = LookAt(centers[i], Eigen::Vector3d(0, 0, 0.3), Eigen::Vector3d::UnitZ());
  }
  std::ofstream cams(JoinPath(options.dir, "cams.txt"));
  cams.precision(17);
  std::mt19937 rng(1234);
  std::normal_distribution<float> noise(0.0f, 0.001f);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d R = poses[i].topLeftCorner<3, 3>();
    cv::Mat depth(options.height, options.width, CV_32FC1, cv::Scalar(0));
    cv::Mat image(options.height, options.width, CV_8UC3, cv::Scalar(0, 0, 0));
    for (int row = 0; row < options.height; ++row) {
      for (int col = 0; col < options.width; ++col) {
        const Eigen::Vector3d ray_cam((col - K(0, 2)) / f, (row - K(1, 2)) / f, 1.0);
        const Eigen::Vector3d d = (R.transpose() * ray_cam).normalized();
        double s;
        Eigen::Vector3d color = Eigen::Vector3d::Zero();
        if (!Trace(centers[i], d, &s, &color)) continue;
        const double z = (R * (s * d)).z();  // z-depth in the camera frame
        depth.at<float>(row, col) = static_cast<float>(z) * (1.0f + noise(rng));
        for (int c = 0; c < 3; ++c) {
          image.at<cv::Vec3b>(row, col)[c] = static_cast<uint8_t>(std::clamp(color[c] * 255.0, 0.0, 255.0));
        }
      }
    }
    char name[32];
    std::snprintf(name, sizeof(name), "%08d", i);
    io::WritePfm(JoinPath(options.dir, std::string("depth/") + name + ".pfm"), depth);
    io::WriteImageRgb(JoinPath(options.dir, std::string("images/") + name + ".png"), image);
    cams << i;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cams << ' ' << K(r, c);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) cams << ' ' << poses[i](r, c);
    cams << '\n';
  }
  // Sources: the nearest camera centres among ALL views; a child fusing N views keeps those < N.
  std::ofstream pairs(JoinPath(options.dir, "sources.txt"));
  for (int i = 0; i < n; ++i) {
    std::vector<std::pair<double, int>> by_distance;
    for (int j = 0; j < n; ++j) {
      if (j != i) by_distance.emplace_back((centers[i] - centers[j]).norm(), j);
    }
    std::sort(by_distance.begin(), by_distance.end());
    pairs << i;
    for (size_t k = 0; k < by_distance.size() && k < 40; ++k) pairs << ' ' << by_distance[k].second;
    pairs << '\n';
  }
  THROW_CHECK(cams.good() && pairs.good()) << "cannot write the scene in " << options.dir;
}

}  // namespace igev::synthetic
