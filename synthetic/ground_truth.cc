#include "synthetic/ground_truth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <unordered_set>

#include "io/base/check.h"

namespace igev::synthetic {
namespace {

bool DepthConsistent(float depth, double expected, double tolerance) {
  return depth > 0 && std::abs(depth - expected) <= tolerance * expected;
}

double ViewAngleWeight(double theta_deg) {
  constexpr double kTheta0 = 5, kSigma1 = 1, kSigma2 = 10;  // MVSNet's view-selection constants
  const double sigma = theta_deg <= kTheta0 ? kSigma1 : kSigma2;
  return std::exp(-(theta_deg - kTheta0) * (theta_deg - kTheta0) / (2 * sigma * sigma));
}

}  // namespace

WarpResult WarpWithDepth(const cv::Mat& source_image, const PinholeCamera& source, const cv::Mat& source_depth,
                         const PinholeCamera& reference, const cv::Mat& reference_depth,
                         double max_relative_depth_error) {
  THROW_CHECK_EQ(source_depth.type(), CV_32F);
  THROW_CHECK_EQ(reference_depth.type(), CV_32F);
  THROW_CHECK(source_image.size() == source_depth.size());
  cv::Mat src;
  source_image.convertTo(src, CV_MAKETYPE(CV_32F, source_image.channels()));
  const int channels = src.channels();
  WarpResult result;
  result.image = cv::Mat(reference_depth.size(), src.type(), cv::Scalar::all(0));
  result.valid = cv::Mat(reference_depth.size(), CV_8U, cv::Scalar(0));
  for (int row = 0; row < reference_depth.rows; ++row) {
    for (int col = 0; col < reference_depth.cols; ++col) {
      const float z = reference_depth.at<float>(row, col);
      if (z <= 0) continue;
      const Eigen::Vector3d p = source.Project(reference.Unproject(col, row, z));
      if (p.z() <= 0) continue;
      const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= src.cols || y0 + 1 >= src.rows) continue;
      bool visible = true;
      for (int dy = 0; dy <= 1 && visible; ++dy) {
        for (int dx = 0; dx <= 1 && visible; ++dx) {
          visible = DepthConsistent(source_depth.at<float>(y0 + dy, x0 + dx), p.z(), max_relative_depth_error);
        }
      }
      if (!visible) continue;
      const float fx = static_cast<float>(p.x() - x0), fy = static_cast<float>(p.y() - y0);
      const float* r0 = src.ptr<float>(y0) + x0 * channels;
      const float* r1 = src.ptr<float>(y0 + 1) + x0 * channels;
      float* dst = result.image.ptr<float>(row) + col * channels;
      for (int c = 0; c < channels; ++c) {
        dst[c] = (r0[c] * (1 - fx) + r0[channels + c] * fx) * (1 - fy) +
                 (r1[c] * (1 - fx) + r1[channels + c] * fx) * fy;
      }
      result.valid.at<uint8_t>(row, col) = 255;
    }
  }
  return result;
}

std::vector<io::ViewPair> ComputeViewPairs(const std::vector<PinholeCamera>& cameras,
                                           const std::vector<cv::Mat>& depths, int max_sources, int stride) {
  THROW_CHECK_EQ(cameras.size(), depths.size());
  THROW_CHECK(max_sources >= 1 && stride >= 1);
  const int n = static_cast<int>(cameras.size());
  std::vector<io::ViewPair> pairs(n);
  for (int ref = 0; ref < n; ++ref) {
    std::vector<double> scores(n, 0);
    const Eigen::Vector3d ref_centre = cameras[ref].Center();
    for (int row = stride / 2; row < depths[ref].rows; row += stride) {
      for (int col = stride / 2; col < depths[ref].cols; col += stride) {
        const float z = depths[ref].at<float>(row, col);
        if (z <= 0) continue;
        const Eigen::Vector3d x = cameras[ref].Unproject(col, row, z);
        for (int src = 0; src < n; ++src) {
          if (src == ref) continue;
          const Eigen::Vector3d p = cameras[src].Project(x);
          const int u = static_cast<int>(std::lround(p.x())), v = static_cast<int>(std::lround(p.y()));
          if (p.z() <= 0 || u < 0 || v < 0 || u >= depths[src].cols || v >= depths[src].rows) continue;
          if (!DepthConsistent(depths[src].at<float>(v, u), p.z(), 0.01)) continue;
          const Eigen::Vector3d a = (ref_centre - x).normalized(), b = (cameras[src].Center() - x).normalized();
          const double theta = std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI;
          scores[src] += ViewAngleWeight(theta);
        }
      }
    }
    std::vector<int> order;
    for (int src = 0; src < n; ++src) {
      if (src != ref && scores[src] > 0) order.push_back(src);
    }
    // Ties broken by view id, so the order is deterministic.
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return std::tie(scores[b], a) < std::tie(scores[a], b);
    });
    if (static_cast<int>(order.size()) > max_sources) order.resize(max_sources);
    pairs[ref].ref_id = ref;
    for (int src : order) pairs[ref].sources.emplace_back(src, scores[src]);
  }
  return pairs;
}

cv::Mat DisparityFromDepth(const cv::Mat& depth, double focal, double baseline) {
  THROW_CHECK_EQ(depth.type(), CV_32F);
  cv::Mat disparity(depth.size(), CV_32F);
  const float fb = static_cast<float>(focal * baseline);
  for (int i = 0; i < depth.rows * depth.cols; ++i) {
    const float z = depth.ptr<float>()[i];
    disparity.ptr<float>()[i] = z > 0 ? fb / z : std::numeric_limits<float>::infinity();
  }
  return disparity;
}

std::pair<double, double> DepthRange(const cv::Mat& depth, double margin) {
  THROW_CHECK_EQ(depth.type(), CV_32F);
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (int i = 0; i < depth.rows * depth.cols; ++i) {
    const float z = depth.ptr<float>()[i];
    if (z > 0) {
      lo = std::min<double>(lo, z);
      hi = std::max<double>(hi, z);
    }
  }
  THROW_CHECK_GT(hi, 0.0) << "depth map without valid pixels";
  return {lo * (1 - margin), hi * (1 + margin)};
}

io::PointCloud BackprojectDepth(const PinholeCamera& camera, const cv::Mat& depth, const cv::Mat& rgb, int stride) {
  THROW_CHECK_EQ(depth.type(), CV_32F);
  THROW_CHECK(rgb.empty() || (rgb.type() == CV_8UC3 && rgb.size() == depth.size()));
  io::PointCloud cloud;
  for (int row = 0; row < depth.rows; row += stride) {
    for (int col = 0; col < depth.cols; col += stride) {
      const float z = depth.at<float>(row, col);
      if (z <= 0) continue;
      cloud.points.push_back(camera.Unproject(col, row, z).cast<float>());
      if (!rgb.empty()) {
        const cv::Vec3b& c = rgb.at<cv::Vec3b>(row, col);
        cloud.colors.push_back({c[0], c[1], c[2]});
      }
    }
  }
  return cloud;
}

io::PointCloud VoxelDownsample(const io::PointCloud& cloud, double voxel) {
  THROW_CHECK_GT(voxel, 0.0);
  struct KeyHash {
    size_t operator()(const std::tuple<int64_t, int64_t, int64_t>& k) const {
      return std::hash<int64_t>()(std::get<0>(k) * 73856093LL ^ std::get<1>(k) * 19349663LL ^
                                  std::get<2>(k) * 83492791LL);
    }
  };
  std::unordered_set<std::tuple<int64_t, int64_t, int64_t>, KeyHash> seen;
  io::PointCloud out;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    const auto key = std::make_tuple(static_cast<int64_t>(std::floor(p.x() / voxel)),
                                     static_cast<int64_t>(std::floor(p.y() / voxel)),
                                     static_cast<int64_t>(std::floor(p.z() / voxel)));
    if (!seen.insert(key).second) continue;
    out.points.push_back(p);
    if (cloud.HasNormals()) out.normals.push_back(cloud.normals[i]);
    if (cloud.HasColors()) out.colors.push_back(cloud.colors[i]);
  }
  return out;
}

io::TriangleMesh SceneToMesh(const Scene& scene) {
  io::TriangleMesh mesh;
  for (const auto& object : scene.objects) {
    const int base = static_cast<int>(mesh.vertices.size());
    for (const auto& v : object.mesh.vertices) mesh.vertices.push_back(object.world_from_object * v + object.position);
    for (const auto& n : object.mesh.normals) mesh.vertex_normals.push_back(object.world_from_object * n);
    for (const auto& t : object.mesh.triangles) mesh.triangles.push_back(t + Eigen::Vector3i::Constant(base));
  }
  return mesh;
}

}  // namespace igev::synthetic
