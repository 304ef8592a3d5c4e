#include "fusion/meshing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>

#include "io/base/check.h"
#include "io/base/logging.h"
#include "io/base/progress.h"

namespace igev::fusion {

bool MeshingOptions::Check() const {
  THROW_CHECK(depth >= 1 && depth <= 16) << "Poisson depth " << depth;
  THROW_CHECK_GT(scale, 0);
  THROW_CHECK(density_quantile >= 0 && density_quantile < 1) << density_quantile;
  THROW_CHECK_GE(normal_neighbors, 3);
  THROW_CHECK(outlier_quantile >= 0 && outlier_quantile < 0.5) << outlier_quantile;
  return true;
}

io::TriangleMesh MeshPointCloud(const io::PointCloud& cloud, const MeshingOptions& options, MeshingStats* stats) {
  THROW_CHECK(options.Check());
  THROW_CHECK_GT(cloud.size(), 0u) << "meshing: the point cloud is empty";
  Timer timer;
  MeshingStats local;
  MeshingStats& st = stats ? *stats : local;
  st = MeshingStats();
  st.input_points = cloud.size();

  // Robust bounds of the input (see MeshingOptions::outlier_quantile).
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  if (options.bounds_margin >= 0) {
    std::vector<float> values(cloud.size());
    for (int axis = 0; axis < 3; ++axis) {
      for (size_t i = 0; i < cloud.size(); ++i) values[i] = cloud.points[i][axis];
      const size_t q = static_cast<size_t>(options.outlier_quantile * (cloud.size() - 1));
      std::nth_element(values.begin(), values.begin() + q, values.end());
      lo[axis] = values[q];
      std::nth_element(values.begin(), values.begin() + (cloud.size() - 1 - q), values.end());
      hi[axis] = values[cloud.size() - 1 - q];
    }
    const double margin = options.bounds_margin * (hi - lo).norm();
    lo.array() -= margin;
    hi.array() += margin;
  }
  auto inside = [&](const Eigen::Vector3d& p) { return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all(); };

  open3d::geometry::PointCloud pcd;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.points[i].cast<double>();
    if (!inside(p)) continue;
    pcd.points_.push_back(p);
    if (cloud.HasColors()) {
      const auto& c = cloud.colors[i];
      pcd.colors_.emplace_back(c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
    }
    if (cloud.HasNormals()) pcd.normals_.push_back(cloud.normals[i].cast<double>());
  }
  st.points_used = pcd.points_.size();
  THROW_CHECK_GE(pcd.points_.size(), 3u) << "meshing: fewer than 3 points inside the robust bounds";
  if (st.points_used < cloud.size()) {
    LOG_INFO << "Meshing: " << cloud.size() - st.points_used << " far points outside the robust bounds dropped";
  }
  if (!cloud.HasNormals()) {
    LOG_INFO << "Meshing: estimating normals (" << options.normal_neighbors << " neighbours)";
    pcd.EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(options.normal_neighbors));
    pcd.OrientNormalsConsistentTangentPlane(std::min<size_t>(options.normal_neighbors, pcd.points_.size() - 1));
  }

  const int threads = options.num_threads > 0 ? options.num_threads
                                              : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  LOG_INFO << "Meshing " << cloud.size() << " points: screened Poisson, depth " << options.depth;
  auto [mesh, densities] = open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(
      pcd, options.depth, 0.0f, static_cast<float>(options.scale), options.linear_fit, threads);
  THROW_CHECK(mesh != nullptr && densities.size() == mesh->vertices_.size()) << "Poisson reconstruction failed";
  st.poisson_vertices = mesh->vertices_.size();
  st.poisson_triangles = mesh->triangles_.size();

  std::vector<bool> remove(mesh->vertices_.size(), false);
  if (options.density_quantile > 0 && !densities.empty()) {
    std::vector<double> sorted = densities;
    const size_t q = std::min(sorted.size() - 1, static_cast<size_t>(options.density_quantile * sorted.size()));
    std::nth_element(sorted.begin(), sorted.begin() + q, sorted.end());
    st.density_threshold = sorted[q];
    for (size_t i = 0; i < densities.size(); ++i) {
      if (densities[i] < st.density_threshold) remove[i] = true;
    }
  }
  for (size_t i = 0; i < mesh->vertices_.size(); ++i) {
    if (!inside(mesh->vertices_[i])) remove[i] = true;
  }
  mesh->RemoveVerticesByMask(remove);
  mesh->RemoveDegenerateTriangles();
  mesh->RemoveUnreferencedVertices();
  mesh->ComputeVertexNormals();

  io::TriangleMesh out;
  out.vertices.reserve(mesh->vertices_.size());
  for (const Eigen::Vector3d& v : mesh->vertices_) out.vertices.push_back(v.cast<float>());
  for (const Eigen::Vector3d& n : mesh->vertex_normals_) out.vertex_normals.push_back(n.cast<float>());
  if (mesh->HasVertexColors()) {
    for (const Eigen::Vector3d& c : mesh->vertex_colors_) {
      std::array<uint8_t, 3> rgb;
      for (int k = 0; k < 3; ++k) rgb[k] = static_cast<uint8_t>(std::lround(std::clamp(c[k], 0.0, 1.0) * 255.0));
      out.vertex_colors.push_back(rgb);
    }
  }
  out.triangles.assign(mesh->triangles_.begin(), mesh->triangles_.end());
  st.vertices = out.vertices.size();
  st.triangles = out.triangles.size();
  st.seconds = timer.ElapsedSeconds();
  LOG_INFO << "Meshing: Poisson gave " << st.poisson_vertices << " vertices / " << st.poisson_triangles
           << " triangles; after trimming " << st.vertices << " / " << st.triangles << " ("
           << FormatDuration(st.seconds) << ")";
  return out;
}

MeshingStats RunMeshing(const std::string& input_ply, const std::string& output_ply, const std::string& obj_path,
                        const MeshingOptions& options) {
  THROW_CHECK(options.Check());
  const io::PointCloud cloud = io::ReadPointCloudPly(input_ply);
  MeshingStats stats;
  const io::TriangleMesh mesh = MeshPointCloud(cloud, options, &stats);
  THROW_CHECK(!mesh.triangles.empty()) << input_ply << ": meshing produced no triangles (try a lower density_quantile)";
  if (!output_ply.empty()) io::WriteTriangleMeshPly(output_ply, mesh);
  if (!obj_path.empty()) io::WriteTriangleMeshObj(obj_path, mesh);
  return stats;
}

}  // namespace igev::fusion
