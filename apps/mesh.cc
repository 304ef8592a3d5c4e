// igev_mesh: screened Poisson surface reconstruction of a point cloud with density-based trimming.
//
//   igev_mesh --input fused.ply --output meshed-poisson.ply [--obj meshed-poisson.obj]
//             [--depth 9] [--density-quantile 0.05] [--outlier-quantile 0.01]
// The cloud should carry normals (igev_fuse writes them); otherwise they are estimated from the
// nearest neighbours. Exit status 1 on bad input (the message names the file); outputs are atomic.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <string>

#include "apps/app_util.h"
#include "fusion/meshing.h"
#include "io/base/logging.h"

int main(int argc, char** argv) {
  using namespace igev;
  fusion::MeshingOptions options;
  std::string input, output, obj;
  CLI::App app{"Mesh a point cloud: screened Poisson (Open3D) + density trimming"};
  app.add_option("--input", input, "point cloud PLY (with normals ideally)")->required();
  app.add_option("--output", output, "mesh PLY to write")->required();
  app.add_option("--obj", obj, "also write the mesh as Wavefront OBJ");
  app.add_option("--depth", options.depth, "Poisson octree depth (finer = more memory)")->check(CLI::Range(1, 16));
  app.add_option("--scale", options.scale, "reconstruction cube / samples' bounding cube");
  app.add_flag("--linear-fit", options.linear_fit, "PoissonRecon --linearFit");
  app.add_option("--density-quantile", options.density_quantile,
                 "trim vertices whose density is below this quantile (0 = off; 0.1-0.2 for open scenes)");
  app.add_option("--outlier-quantile", options.outlier_quantile,
                 "robust bounds: per-axis quantiles [q, 1-q] of the points (0 = plain bounding box)");
  app.add_option("--bounds-margin", options.bounds_margin,
                 "robust bounds enlarged by this fraction of their diagonal; points and vertices outside are "
                 "dropped (<0 = off)");
  app.add_option("--normal-neighbors", options.normal_neighbors, "k for normal estimation when the cloud has none");
  app.add_option("--tile-points", options.tile_points,
                 "mesh in tiles of at most this many points, each with its overlap (0: one solve); memory then "
                 "follows the tile");
  app.add_option("--tile-overlap", options.tile_overlap, "overlap of a tile on each side, x its longest side")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--threads", options.num_threads, "Poisson threads (0: all cores; default 1, OpenMP is slow on a busy machine)");
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_mesh", [&] {
    const fusion::MeshingStats stats = fusion::RunMeshing(input, output, obj, options);
    LOG_INFO << "mesh: " << stats.vertices << " vertices, " << stats.triangles << " triangles -> " << output
             << (obj.empty() ? "" : " and " + obj);
    return EXIT_SUCCESS;
  });
}
