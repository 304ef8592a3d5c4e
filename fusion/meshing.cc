#include "fusion/meshing.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <tuple>
#include <utility>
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
  THROW_CHECK(tile_overlap >= 0 && tile_overlap <= 1) << "tile overlap " << tile_overlap;
  THROW_CHECK_GE(normal_neighbors, 3);
  THROW_CHECK(outlier_quantile >= 0 && outlier_quantile < 0.5) << outlier_quantile;
  return true;
}

namespace {

using Box = std::pair<Eigen::Vector3d, Eigen::Vector3d>;  // lo, hi

bool InBox(const Eigen::Vector3d& p, const Box& b) {
  return (p.array() >= b.first.array()).all() && (p.array() <= b.second.array()).all();
}

// Bounding box of a non-empty set of points.
Box BoundsOf(const std::vector<Eigen::Vector3d>& points) {
  Box box(points[0], points[0]);
  for (const Eigen::Vector3d& p : points) {
    box.first = box.first.cwiseMin(p);
    box.second = box.second.cwiseMax(p);
  }
  return box;
}

// Screened Poisson on `pcd` at `depth` in a cube `scale` times the samples' bounding cube: the mesh
// and each vertex's density.
std::pair<std::shared_ptr<open3d::geometry::TriangleMesh>, std::vector<double>> Solve(
    const open3d::geometry::PointCloud& pcd, int depth, double scale, const MeshingOptions& options, int threads,
    MeshingStats* st) {
  auto [mesh, densities] = open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(
      pcd, depth, 0.0f, static_cast<float>(scale), options.linear_fit, threads);
  THROW_CHECK(mesh != nullptr && densities.size() == mesh->vertices_.size()) << "Poisson reconstruction failed";
  st->poisson_vertices += mesh->vertices_.size();
  st->poisson_triangles += mesh->triangles_.size();
  return {mesh, densities};
}

// Removes the vertices below the density quantile (over the vertices that triangles use) and
// those outside `keep`, with their triangles.
void Trim(open3d::geometry::TriangleMesh* mesh, const std::vector<double>& densities, const MeshingOptions& options,
          const std::function<bool(const Eigen::Vector3d&)>& keep, MeshingStats* st) {
  std::vector<bool> remove(mesh->vertices_.size(), false);
  if (options.density_quantile > 0 && !densities.empty()) {
    std::vector<bool> used(mesh->vertices_.size(), false);
    for (const Eigen::Vector3i& t : mesh->triangles_) used[t[0]] = used[t[1]] = used[t[2]] = true;
    std::vector<double> sorted;
    for (size_t i = 0; i < densities.size(); ++i) {
      if (used[i]) sorted.push_back(densities[i]);
    }
    if (!sorted.empty()) {
      const size_t q = std::min(sorted.size() - 1, static_cast<size_t>(options.density_quantile * sorted.size()));
      std::nth_element(sorted.begin(), sorted.begin() + q, sorted.end());
      st->density_threshold = sorted[q];
      for (size_t i = 0; i < densities.size(); ++i) {
        if (densities[i] < st->density_threshold) remove[i] = true;
      }
    }
  }
  for (size_t i = 0; i < mesh->vertices_.size(); ++i) {
    if (!keep(mesh->vertices_[i])) remove[i] = true;
  }
  mesh->RemoveVerticesByMask(remove);
}

// Median splits along the longest side until every leaf holds at most `max_points` points.
void SplitIntoTiles(const std::vector<Eigen::Vector3d>& points, std::vector<size_t> indices, const Box& box,
                    size_t max_points, std::vector<Box>* tiles) {
  if (indices.size() <= max_points) {
    tiles->push_back(box);
    return;
  }
  int axis = 0;
  (box.second - box.first).maxCoeff(&axis);
  const auto mid = indices.begin() + indices.size() / 2;
  std::nth_element(indices.begin(), mid, indices.end(),
                   [&](size_t a, size_t b) { return points[a][axis] < points[b][axis]; });
  const double split = points[*mid][axis];
  Box left = box, right = box;
  left.second[axis] = split;
  right.first[axis] = split;
  std::vector<size_t> right_indices(mid, indices.end());
  indices.erase(mid, indices.end());
  SplitIntoTiles(points, std::move(indices), left, max_points, tiles);
  SplitIntoTiles(points, std::move(right_indices), right, max_points, tiles);
}

// Tiled meshing (MeshingOptions.tile_points): each tile solved with its overlap, its triangles kept
// where their centroid lies in the tile (ties on a shared face go to the tile with the lower side).
// Returns the merged mesh untrimmed, with every vertex's density in `densities`, so that one
// density quantile over the whole scene trims it, as it does a one-piece mesh (a tile's own
// quantile would keep the surface Poisson invents in a tile with little data).
std::shared_ptr<open3d::geometry::TriangleMesh> MeshTiles(const open3d::geometry::PointCloud& pcd,
                                                          const MeshingOptions& options, int threads,
                                                          std::vector<double>* densities, MeshingStats* st) {
  const Box bounds = BoundsOf(pcd.points_);
  std::vector<size_t> all(pcd.points_.size());
  std::iota(all.begin(), all.end(), 0);
  std::vector<Box> tiles;
  SplitIntoTiles(pcd.points_, std::move(all), bounds, options.tile_points, &tiles);
  // The one-piece solve's finest cell: its cube (the bounds' longest side x scale) / 2^depth.
  const double cell = (bounds.second - bounds.first).maxCoeff() * options.scale / std::pow(2.0, options.depth);
  LOG_INFO << "Meshing " << pcd.points_.size() << " points in " << tiles.size() << " tiles of at most "
           << options.tile_points << " points (cell " << cell << ")";
  st->tiles = static_cast<int>(tiles.size());
  auto merged = std::make_shared<open3d::geometry::TriangleMesh>();
  ProgressReporter progress("meshing tiles", static_cast<int>(tiles.size()));
  for (size_t t = 0; t < tiles.size(); ++t) {
    const Box& core = tiles[t];
    const double margin = options.tile_overlap * (core.second - core.first).maxCoeff();
    Box expanded(core.first.array() - margin, core.second.array() + margin);
    open3d::geometry::PointCloud part;
    for (size_t i = 0; i < pcd.points_.size(); ++i) {
      if (!InBox(pcd.points_[i], expanded)) continue;
      part.points_.push_back(pcd.points_[i]);
      part.normals_.push_back(pcd.normals_[i]);
      if (pcd.HasColors()) part.colors_.push_back(pcd.colors_[i]);
    }
    st->largest_tile_points = std::max(st->largest_tile_points, part.points_.size());
    if (part.points_.size() < 3) {
      progress.Skip("tile " + std::to_string(t), "fewer than 3 points");
      continue;
    }
    const Box part_box = BoundsOf(part.points_);
    // The tile's cube: at least `scale` times its samples' cube, grown to a power-of-two multiple of
    // the one-piece cell, so that both solves have the same finest cell.
    const double extent = std::max((part_box.second - part_box.first).maxCoeff(), 1e-12);
    const int depth =
        std::clamp(static_cast<int>(std::ceil(std::log2(extent * options.scale / cell) - 1e-9)), 1, options.depth);
    const double scale = std::max(options.scale, cell * std::pow(2.0, depth) / extent);
    const auto [mesh, tile_densities] = Solve(part, depth, scale, options, threads, st);
    // Ownership: the tile's half-open box [lo, hi), closed where it touches the bounds' far side.
    const auto owns = [&](const Eigen::Vector3d& c) {
      for (int a = 0; a < 3; ++a) {
        if (c[a] < core.first[a] && core.first[a] > bounds.first[a]) return false;
        if (c[a] >= core.second[a] && core.second[a] < bounds.second[a]) return false;
      }
      return true;
    };
    const int offset = static_cast<int>(merged->vertices_.size());
    merged->vertices_.insert(merged->vertices_.end(), mesh->vertices_.begin(), mesh->vertices_.end());
    densities->insert(densities->end(), tile_densities.begin(), tile_densities.end());
    if (mesh->HasVertexColors()) {
      merged->vertex_colors_.insert(merged->vertex_colors_.end(), mesh->vertex_colors_.begin(),
                                    mesh->vertex_colors_.end());
    }
    for (const Eigen::Vector3i& tri : mesh->triangles_) {
      const Eigen::Vector3d centroid =
          (mesh->vertices_[tri[0]] + mesh->vertices_[tri[1]] + mesh->vertices_[tri[2]]) / 3.0;
      if (owns(centroid)) merged->triangles_.push_back(tri.array() + offset);
    }
    progress.Step("tile " + std::to_string(t) + " (" + std::to_string(part.points_.size()) + " points, depth " +
                  std::to_string(depth) + ")");
  }
  return merged;
}

}  // namespace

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
  std::shared_ptr<open3d::geometry::TriangleMesh> mesh;
  if (options.tile_points == 0 || pcd.points_.size() <= options.tile_points) {
    LOG_INFO << "Meshing " << cloud.size() << " points: screened Poisson, depth " << options.depth;
    std::vector<double> densities;
    std::tie(mesh, densities) = Solve(pcd, options.depth, options.scale, options, threads, &st);
    Trim(mesh.get(), densities, options, inside, &st);
    st.largest_tile_points = pcd.points_.size();
  } else {
    std::vector<double> densities;
    mesh = MeshTiles(pcd, options, threads, &densities, &st);
    Trim(mesh.get(), densities, options, inside, &st);
  }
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
