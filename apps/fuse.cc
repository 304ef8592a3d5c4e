// igev_fuse: fuses per-view depth maps into a coloured point cloud with normals (and optionally a
// Poisson mesh).
//
//   igev_fuse --scan DTU/scan1 --depth-dir outputs/scan1/depth_est --output-dir outputs/scan1
//       the authors' DTU test layout (pair.txt, cams/ or cams_1/, images/) with %08d.pfm depth maps;
//       the default (dynamic) filter is evaluate_mvs.py's filter_depth, reproduced exactly.
//   igev_fuse --workspace WS [--depth-outputs OUT]
//       an igev_mvs workspace (COLMAP images/ + sparse/, depth_maps/, cams/); same as `igev_mvs fuse`,
//       including its real-scene limits on the dynamic filter (fusion::RealSceneFusionDefaults).
//   --mode fixed --geo-mask-thres 4 ...     MVSNet/IterMVS fixed thresholds instead.
//   --mesh                                  also writes <out>/meshed-poisson.ply and .obj.
// Writes <out>/fused.ply (or --ply), <out>/mask/<view>_geo.png and _final.png, and
// <out>/fusion_summary.json. Exit status 1 on bad input (the message names the file).
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <string>

#include "apps/app_util.h"
#include "apps/fusion_limit_flags.h"
#include "fusion/fusion.h"
#include "fusion/meshing.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "mvs/pipeline/fusion_bridge.h"
#include "mvs/pipeline/mvs_scene.h"

int main(int argc, char** argv) {
  using namespace igev;
  fusion::FusionOptions options;
  fusion::MeshingOptions mesh_options;
  fusion::DtuLayoutOptions dtu;
  std::string workspace, depth_outputs, output_dir, ply_path, mode = "dynamic", search = "one-pass";
  double log_scale = std::numeric_limits<double>::quiet_NaN();
  // NaN unless given: SetFusionLimits then picks the real-scene limits for --workspace, the authors' for --scan.
  fusion::FusionLimits limits;
  double cache_mib = static_cast<double>(options.max_cache_bytes >> 20);
  bool strict = false, no_normals = false, mesh = false;

  CLI::App app{"Fuse depth maps into a point cloud (IGEV-MVS dynamic consistency filter or fixed thresholds)"};
  auto* scan_opt = app.add_option("--scan", dtu.scan_dir, "DTU-layout scan folder: pair.txt, cams/ or cams_1/, images/");
  app.add_option("--depth-dir", dtu.depth_dir, "depth maps of the scan (%08d.pfm; default <scan>/depth_est)");
  app.add_option("--confidence-dir", dtu.confidence_dir, "confidence maps (%08d.pfm), used by --mode fixed and --min-confidence");
  app.add_option("--depth-pattern", dtu.depth_pattern, "file name pattern of depth/confidence maps");
  auto* ws_opt = app.add_option("--workspace", workspace, "igev_mvs workspace (COLMAP images/ + sparse/)")
                     ->excludes(scan_opt);
  app.add_option("--depth-outputs", depth_outputs, "igev_mvs output folder of --workspace (default: the workspace)")
      ->needs(ws_opt);
  app.add_option("--output-dir", output_dir, "where fused.ply, mask/ and fusion_summary.json go "
                                             "(default: the workspace / the depth folder's parent)");
  app.add_option("--ply", ply_path, "path of the fused cloud (default <output-dir>/fused.ply)");
  app.add_option("--mode", mode, "dynamic (the authors' filter_depth) | fixed (MVSNet/IterMVS)")
      ->check(CLI::IsMember({"dynamic", "fixed"}));
  app.add_option("--search", search, "dynamic: one-pass (exact, 2 passes) | recompute (the authors' 10 passes)")
      ->check(CLI::IsMember({"one-pass", "recompute"}));
  app.add_option("--log-scale", log_scale, "dynamic: use this t = log10 threshold scale, no search");
  app.add_option("--target-ratio", options.dynamic_target_ratio, "dynamic: mean kept-pixel ratio of the search");
  apps::AddFusionLimitOptions(&app, &limits, &options.texture_window, "--workspace", "--scan");
  app.add_option("--rounds", options.dynamic_rounds, "dynamic: binary-search rounds")->check(CLI::Range(1, 16));
  app.add_option("--geo-pixel-thres", options.geo_pixel_thres, "fixed: max reprojection error (px)");
  app.add_option("--geo-depth-thres", options.geo_depth_thres, "fixed: max relative depth error");
  app.add_option("--geo-mask-thres", options.geo_mask_thres, "fixed: min consistent source views (DTU 4, T&T 5-6, "
                                                             "ETH3D 1-2, custom 3)");
  app.add_option("--photo-thres", options.photo_thres, "fixed: min confidence (where confidence maps exist)");
  app.add_option("--max-sources", options.max_source_views, "source views used per reference")
      ->check(CLI::Range(1, 10));
  app.add_flag("--strict", strict, "fail on a missing/corrupt depth map, image or camera instead of skipping the view");
  app.add_option("--cache-views", options.max_cached_views, "depth maps kept in memory (LRU)")->check(CLI::PositiveNumber);
  app.add_option("--cache-mib", cache_mib, "memory limit of the depth-map cache (MiB)")->check(CLI::NonNegativeNumber);
  app.add_option("--threads", options.num_threads, "worker threads (0: all cores)");
  app.add_flag("--no-normals", no_normals, "do not estimate normals");
  app.add_flag("--mesh", mesh, "also mesh the cloud (screened Poisson): <out>/meshed-poisson.ply and .obj");
  app.add_option("--mesh-depth", mesh_options.depth, "Poisson octree depth")->check(CLI::Range(1, 16));
  app.add_option("--mesh-density-quantile", mesh_options.density_quantile, "trim vertices below this density quantile");
  CLI11_PARSE(app, argc, argv);

  return igev::apps::RunReportingErrors("igev_fuse", [&] {
    options.mode = fusion::ParseFusionMode(mode);
    options.dynamic_search = search == "recompute" ? fusion::DynamicSearch::kRecompute : fusion::DynamicSearch::kOnePass;
    if (!std::isnan(log_scale)) options.dynamic_log_scale = log_scale;
    options.skip_bad_views = !strict;
    options.estimate_normals = !no_normals;
    options.max_cache_bytes = static_cast<int64_t>(cache_mib * (1 << 20));
    fusion::SetFusionLimits(&options, /*colmap_workspace=*/!workspace.empty(), limits);
    THROW_CHECK(options.Check());

    fusion::FusionInput input;
    if (!dtu.scan_dir.empty()) {
      if (dtu.depth_dir.empty()) dtu.depth_dir = JoinPath(dtu.scan_dir, "depth_est");
      if (output_dir.empty()) output_dir = JoinPath(dtu.depth_dir, "..");
      input = fusion::BuildFusionInputFromDtu(dtu);
    } else if (!workspace.empty()) {
      mvs::SceneOptions scene_options;
      scene_options.view_selection.max_sources = options.max_source_views;
      const mvs::MvsScene scene = mvs::LoadColmapScene(workspace, scene_options);
      if (depth_outputs.empty()) depth_outputs = workspace;
      if (output_dir.empty()) output_dir = depth_outputs;
      input = mvs::BuildFusionInputFromOutputs(scene, depth_outputs, options.UsesConfidence());
      if (input.views.empty()) THROW_DATA_ERROR(depth_outputs) << "no depth maps to fuse (run `igev_mvs depth` first)";
    } else {
      throw Error("give --scan (DTU layout) or --workspace (igev_mvs workspace); see --help");
    }
    const fusion::FusionSummary summary = fusion::RunFusion(input, options, output_dir, ply_path);
    const std::string ply = ply_path.empty() ? JoinPath(output_dir, "fused.ply") : ply_path;
    LOG_INFO << "fused cloud: " << summary.num_points << " points -> " << ply;
    if (mesh) {
      const fusion::MeshingStats stats = fusion::RunMeshing(ply, JoinPath(output_dir, "meshed-poisson.ply"),
                                                            JoinPath(output_dir, "meshed-poisson.obj"), mesh_options);
      LOG_INFO << "mesh: " << stats.vertices << " vertices, " << stats.triangles << " triangles -> "
               << JoinPath(output_dir, "meshed-poisson.ply");
    }
    return EXIT_SUCCESS;
  });
}
