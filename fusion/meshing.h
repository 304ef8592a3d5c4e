// Surface meshing of a fused point cloud: screened Poisson reconstruction (Kazhdan & Hoppe 2013,
// through Open3D's TriangleMesh::CreateFromPointCloudPoisson) followed by density-based trimming,
// which is how COLMAP's poisson_mesher (PoissonRecon --trim) and Open3D's tutorial remove the
// surface Poisson invents where there are no samples.
#pragma once

#include <cstddef>
#include <string>

#include "io/point_cloud.h"

namespace igev::fusion {

struct MeshingOptions {
  // Octree depth of the Poisson solve (Open3D default 8; COLMAP's poisson_mesher uses 13). The finest
  // cell is about (bounding cube / 2^depth); memory and time grow ~4x per level. 1..16.
  int depth = 9;
  // Ratio of the reconstruction cube to the samples' bounding cube (Open3D / PoissonRecon default 1.1).
  double scale = 1.1;
  // Open3D / PoissonRecon --linearFit (default off): linear instead of constant iso-value fitting.
  bool linear_fit = false;
  // Density trimming: vertices whose Poisson density (how many samples support the octree node the
  // vertex comes from; Open3D returns it per vertex) is below this quantile of all vertex densities
  // are removed with their triangles. 0 = off; Open3D's tutorial uses 0.01. Raise it (0.1..0.2) for
  // open scenes such as DTU, where Poisson closes the surface far from the data. [0, 1).
  double density_quantile = 0.05;
  // Robust bounds: per axis, the [q, 1 - q] quantiles of the input points, enlarged on each side by
  // bounds_margin times the box's diagonal. Input points outside are dropped before the solve (the
  // Poisson cube follows the samples' bounding box, so a few far outliers -- e.g. fused sky or
  // floor-to-horizon pixels at 1e11 -- would leave the real scene a handful of cells), and mesh
  // vertices outside are removed afterwards. q = 0 uses the plain bounding box; bounds_margin < 0
  // disables both.
  double outlier_quantile = 0.01;
  double bounds_margin = 0.05;
  // Points without normals get normals from their normal_neighbors nearest neighbours (Open3D
  // EstimateNormals), oriented consistently over a tangent-plane graph. Fusion output has normals.
  int normal_neighbors = 30;
  // Threads for the Poisson solve (<= 0: all cores). Default 1: Open3D parallelises it with OpenMP,
  // whose spinning barriers slow the solve many times over on a loaded machine; use more on a
  // dedicated machine (docs/benchmarks.md).
  int num_threads = 1;
  // Tiled meshing for clouds too large for one solve: > 0 splits the robust bounds into tiles of at
  // most this many points (median splits along the longest side), solves each tile with its
  // neighbourhood (tile_overlap x its longest side on every side) at the octree depth that gives the
  // one-piece solve's finest cell, trims it by its own density quantile, and keeps the triangles
  // whose centroid lies in the tile. Memory then follows the largest tile, not the cloud. Seams are
  // not welded: the two sides' surfaces meet within about a cell. 0 = one solve.
  size_t tile_points = 0;
  double tile_overlap = 0.15;

  bool Check() const;
};

struct MeshingStats {
  size_t input_points = 0;
  size_t points_used = 0;        // inside the robust bounds
  size_t poisson_vertices = 0;   // before trimming
  size_t poisson_triangles = 0;
  size_t vertices = 0;           // after trimming
  size_t triangles = 0;
  double density_threshold = 0;  // densities below were trimmed (one solve; tiles trim their own)
  int tiles = 1;                 // Poisson solves
  size_t largest_tile_points = 0;  // points in the largest solve (with its overlap)
  double seconds = 0;
};

// Throws igev::Error on invalid options or an empty cloud. Vertex colours are interpolated from the
// points' colours when the cloud has them; vertex normals are recomputed from the triangles.
io::TriangleMesh MeshPointCloud(const io::PointCloud& cloud, const MeshingOptions& options,
                                MeshingStats* stats = nullptr);

// Reads a PLY point cloud, meshes it and writes the mesh as PLY (binary) and, if obj_path is
// non-empty, as OBJ (both atomic).
MeshingStats RunMeshing(const std::string& input_ply, const std::string& output_ply, const std::string& obj_path,
                        const MeshingOptions& options);

}  // namespace igev::fusion
