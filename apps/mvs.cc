// igev_mvs: multi-view depth estimation with IGEV-MVS, and the whole reconstruction job.
//
//   igev_mvs depth --workspace WS [--out DIR] [--weights W] ...   COLMAP workspace (images/ + sparse/)
//   igev_mvs depth --dtu SCAN [--out DIR] [--weights W] ...       the authors' DTU test layout
//   igev_mvs fuse  --workspace WS | --dtu SCAN [--out DIR] ...    fuse the depth maps of `depth`
//   igev_mvs run   --images DIR --workspace WS [...]              images -> COLMAP -> depth -> fusion -> mesh
//   igev_mvs report --workspace WS [--aligned DIR]                 WS/report.html (run writes it too)
//
// Under an MPI launcher (`mpirun -n N igev_mvs depth|fuse ...`) depth and fuse spread the views over
// the ranks (mvs/pipeline/distributed_depth.h); give each rank --threads (cores per rank).
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>

#include "apps/app_util.h"
#include "apps/fusion_limit_flags.h"
#include "cluster/mpi_world.h"
#include "fusion/fusion.h"
#include "fusion/meshing.h"
#include "io/base/check.h"
#include "io/checkpoint/torch_archive.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "mvs/pipeline/colmap_runner.h"
#include "mvs/pipeline/depth_estimator.h"
#include "mvs/pipeline/depth_summary.h"
#include "mvs/pipeline/distributed_depth.h"
#include "mvs/pipeline/fusion_bridge.h"
#include "mvs/pipeline/mvs_scene.h"
#include "mvs/pipeline/reconstruction.h"
#include "report/html.h"
#include "report/report.h"
#include "report/report_flags.h"

namespace {

using namespace igev;

struct Inputs {
  std::string workspace;
  std::string dtu;
  std::string out;
};

void AddSceneOptions(CLI::App* cmd, mvs::SceneOptions& scene) {
  cmd->add_option("--max-sources", scene.view_selection.max_sources,
                  "Source views kept per reference by view selection (COLMAP input), at most 10")
      ->check(CLI::Range(1, 10));
  cmd->add_option("--depth-min", scene.depth_min_override, "Force this depth range start for every view");
  cmd->add_option("--depth-max", scene.depth_max_override, "Force this depth range end for every view");
  cmd->add_option("--depth-margin", scene.depth_range.near_margin,
                  "Relative widening of the sparse-point depth percentiles (both ends)")
      ->each([&scene](const std::string&) { scene.depth_range.far_margin = scene.depth_range.near_margin; });
}

void AddDepthOptions(CLI::App* cmd, mvs::DepthEstimatorOptions& depth) {
  cmd->add_option("--weights", depth.weights, "IGEV-MVS checkpoint (default: the project's shipped model)");
  cmd->add_option("--views", depth.num_views, "Views per network call: reference + sources")->check(CLI::Range(2, 11));
  cmd->add_option("--iters", depth.iterations, "GRU iterations")->check(CLI::Range(1, 1000));
  cmd->add_option("--max-image-size", depth.max_image_size, "Longer side of the working size (multiple of 32)");
  cmd->add_option("--width", depth.width, "Explicit working width (rounded to a multiple of 32)");
  cmd->add_option("--height", depth.height, "Explicit working height (rounded to a multiple of 32)");
  depth.input_scale = 0;  // until ResolveWeights: the checkpoint's recommendation unless given
  cmd->add_option("--scale", depth.input_scale,
                  "Run the network on the working size (under --max-image-size) times this (default: the "
                  "checkpoint's recommendation, else 1; above 1 enlarges small images)")
      ->check(CLI::Range(0.01, 4.0));
  cmd->add_option("--device", depth.device, "cpu | cuda | cuda:N");
  cmd->add_option("--threads", depth.num_threads, "CPU threads (0: all cores)");
  cmd->add_flag("--overwrite", depth.overwrite, "Recompute views whose depth maps exist");
  cmd->add_flag("--timm054-stem", depth.timm054_stem, "No activation after the backbone stem (timm 0.5.4)");
  cmd->add_flag("--bf16", depth.bf16,
                "bfloat16 inference on CPU for the 2-D convolutions and the GRU (faster where the CPU has "
                "AVX512-BF16; small depth differences, see the IGEV-MVS options)");
  cmd->add_option("--adaptive-threshold", depth.adaptive_threshold,
                  "Stop the GRU iterations once the mean |update| falls below this many depth samples (after 4 "
                  "iterations; 0 = always --iters)")
      ->check(CLI::NonNegativeNumber);
}

// Fusion flags; the limits stay NaN unless given (then SetFusionLimits picks the defaults of the
// input: real-scene limits for a COLMAP workspace, the authors' filter for the DTU layout).
struct FusionFlags {
  std::string mode = "dynamic";
  fusion::FusionLimits limits;
  double cache_mib = -1;  // < 0: FusionOptions' default
};

void AddFusionOptions(CLI::App* cmd, FusionFlags& flags, fusion::FusionOptions& fusion) {
  cmd->add_option("--fusion", flags.mode, "dynamic (the authors' filter_depth search) | fixed")
      ->check(CLI::IsMember({"dynamic", "fixed"}));
  apps::AddFusionLimitOptions(cmd, &flags.limits, &fusion.texture_window, "a COLMAP workspace", "--dtu");
  cmd->add_option("--geo-pixel-thres", fusion.geo_pixel_thres, "fixed mode: max reprojection error (px)");
  cmd->add_option("--geo-depth-thres", fusion.geo_depth_thres, "fixed mode: max relative depth error");
  cmd->add_option("--geo-mask-thres", fusion.geo_mask_thres, "fixed mode: min consistent source views");
  cmd->add_option("--photo-thres", fusion.photo_thres, "fixed mode: min confidence");
  cmd->add_option("--cache-mib", flags.cache_mib,
                  "memory limit of the depth-map cache (MiB, per process; default " +
                      std::to_string(fusion.max_cache_bytes >> 20) + ")")
      ->check(CLI::NonNegativeNumber);
}

mvs::MvsScene LoadScene(const Inputs& in, const mvs::SceneOptions& options) {
  if (!in.dtu.empty()) return mvs::LoadDtuScene(in.dtu, options);
  return mvs::LoadColmapScene(in.workspace, options);
}

std::string OutDir(const Inputs& in) {
  if (!in.out.empty()) return in.out;
  return in.dtu.empty() ? in.workspace : JoinPath(in.dtu, "igev");
}

// The default model when no --weights is given, and the checkpoint's recommended working-size
// scale when no --scale is given.
void ResolveWeights(mvs::DepthEstimatorOptions& depth) {
  if (depth.weights.empty()) {
    depth.weights = apps::DefaultModelPath("igev_mvs");
    if (depth.weights.empty()) {
      throw Error("no --weights given and no shipped default IGEV-MVS model found (looked in " +
                  apps::DefaultModelDir() + "); pass --weights <checkpoint>");
    }
    LOG_INFO << "Using the default model " << depth.weights;
  }
  if (depth.input_scale <= 0) {
    depth.input_scale = ckpt::RecommendedInputScale(depth.weights);
    if (depth.input_scale != 1.0) {
      LOG_INFO << "Working size x " << depth.input_scale << ", as the checkpoint recommends (--scale 1: faster)";
    }
  }
}

// The fusion options of the flags: mode, the limits (a COLMAP workspace gets the real-scene ones
// unless given), the cache size.
fusion::FusionOptions ResolveFusionOptions(const FusionFlags& flags, bool colmap_workspace,
                                           fusion::FusionOptions fusion_options) {
  fusion_options.mode = fusion::ParseFusionMode(flags.mode);
  fusion::SetFusionLimits(&fusion_options, colmap_workspace, flags.limits);
  if (flags.cache_mib >= 0) fusion_options.max_cache_bytes = static_cast<int64_t>(flags.cache_mib * (1 << 20));
  return fusion_options;
}


// Everything the command line sets, for all four subcommands.
struct CommandLine {
  Inputs in;
  mvs::SceneOptions scene_options;
  mvs::DepthEstimatorOptions depth_options;
  fusion::FusionOptions fusion_options;
  fusion::MeshingOptions mesh_options;
  mvs::ColmapOptions colmap_options;
  FusionFlags fusion_flags;
  std::string images_dir;
  bool no_mesh = false;
  std::string stop_after;
  report::WorkspaceReportOptions report_options;
};

CLI::App* AddDepthCommand(CLI::App* app, CommandLine* c) {
  CLI::App* depth = app->add_subcommand("depth", "Depth maps for every view of a COLMAP workspace or a DTU scan");
  auto* ws_opt = depth->add_option("--workspace", c->in.workspace, "COLMAP workspace: images/ + sparse/ (undistorted)");
  depth->add_option("--dtu", c->in.dtu, "DTU-layout scan: images/, cams/ or cams_1/, pair.txt")->excludes(ws_opt);
  depth->add_option("--out", c->in.out, "Output folder (default: the workspace, or <scan>/igev)");
  AddSceneOptions(depth, c->scene_options);
  AddDepthOptions(depth, c->depth_options);

  return depth;
}

CLI::App* AddFuseCommand(CLI::App* app, CommandLine* c) {
  CLI::App* fuse = app->add_subcommand("fuse", "Fuse the depth maps written by `depth` into fused.ply");
  auto* ws_opt2 = fuse->add_option("--workspace", c->in.workspace, "COLMAP workspace");
  fuse->add_option("--dtu", c->in.dtu, "DTU-layout scan")->excludes(ws_opt2);
  fuse->add_option("--out", c->in.out, "Folder of the depth outputs (default as for `depth`)");
  AddSceneOptions(fuse, c->scene_options);
  AddFusionOptions(fuse, c->fusion_flags, c->fusion_options);
  fuse->add_option("--threads", c->fusion_options.num_threads, "Fusion threads per process (0: all cores)")
      ->check(CLI::NonNegativeNumber);

  return fuse;
}

CLI::App* AddRunCommand(CLI::App* app, CommandLine* c) {
  CLI::App* run = app->add_subcommand("run", "Whole job: images -> COLMAP -> depth -> fusion -> mesh");
  run->add_option("--images", c->images_dir, "Folder of input images (not <workspace>/images)")->required();
  run->add_option("--workspace", c->in.workspace, "Workspace to create/resume")->required();
  run->add_option("--matcher", c->colmap_options.matcher,
                  "auto (exhaustive, vocab_tree from --large-scene images) | exhaustive | sequential | vocab_tree")
      ->check(CLI::IsMember({"auto", "exhaustive", "sequential", "vocab_tree"}));
  run->add_option("--mapper", c->colmap_options.mapper,
                  "auto (incremental, hierarchical from --large-scene images) | incremental | hierarchical")
      ->check(CLI::IsMember({"auto", "incremental", "hierarchical"}));
  run->add_option("--large-scene", c->colmap_options.large_scene_images,
                  "image count from which --matcher/--mapper auto choose vocab_tree / hierarchical")
      ->check(CLI::PositiveNumber);
  run->add_option("--camera-model", c->colmap_options.camera_model, "COLMAP camera model for the images");
  run->add_option("--sift-max-image-size", c->colmap_options.sift_max_image_size, "SIFT extraction image size");
  run->add_option("--sfm-attempts", c->colmap_options.sfm_attempts,
                  "COLMAP matching + mapping runs; the model with the most registered images, then the most "
                  "3-D points, is kept (COLMAP's matches differ from run to run)")
      ->check(CLI::Range(1, 20));
  run->add_flag("--no-mesh", c->no_mesh, "Stop after fusion");
  run->add_option("--stop-after", c->stop_after,
                  "sparse | depth: stop after that stage (e.g. COLMAP here, then `mpirun ... igev_mvs depth` and "
                  "`fuse` on a cluster)")
      ->check(CLI::IsMember({"sparse", "depth"}));
  run->add_option("--mesh-depth", c->mesh_options.depth, "Poisson octree depth");
  run->add_option("--mesh-tile-points", c->mesh_options.tile_points,
                  "mesh in tiles of at most this many points (0: one Poisson solve); for large scenes");
  run->add_option("--mesh-trim", c->mesh_options.density_quantile, "Poisson density trimming quantile");
  AddSceneOptions(run, c->scene_options);
  AddDepthOptions(run, c->depth_options);
  AddFusionOptions(run, c->fusion_flags, c->fusion_options);
  report::AddWorkspaceReportFlags(run, &c->report_options, /*with_aligned=*/false);

  return run;
}

CLI::App* AddReportCommand(CLI::App* app, CommandLine* c) {
  CLI::App* report_cmd = app->add_subcommand(
      "report", "Write WS/report.html (3-D view, gallery, figures) for an existing workspace; `run` writes it too");
  report_cmd->add_option("--workspace", c->in.workspace, "Workspace of `igev_mvs run`")->required();
  report::AddWorkspaceReportFlags(report_cmd, &c->report_options);

  return report_cmd;
}

// `igev_mvs run`: the whole job (mvs::RunReconstruction), then the report.
int RunWholeJob(CommandLine& c) {
  if (cluster::World().size() > 1) {
    throw Error("`igev_mvs run` runs in one process (COLMAP's steps are not split over ranks): run it with "
                "--stop-after sparse, then `mpirun -n N igev_mvs depth --workspace WS` and `... fuse`");
  }
  Timer total;
  ResolveWeights(c.depth_options);
  mvs::ReconstructionOptions job;
  job.images_dir = c.images_dir;
  job.workspace = c.in.workspace;
  job.colmap = c.colmap_options;
  job.scene = c.scene_options;
  job.depth = c.depth_options;
  job.fusion = ResolveFusionOptions(c.fusion_flags, /*colmap_workspace=*/true, c.fusion_options);
  job.mesh = c.mesh_options;
  job.mesh_enabled = !c.no_mesh;
  job.stop_after = c.stop_after;
  const mvs::ReconstructionResult result = mvs::RunReconstruction(job);
  if (!c.stop_after.empty()) {
    report::RecordRunTimes(c.in.workspace, result.stage_times);
    return EXIT_SUCCESS;
  }
  // The report is a view of the outputs: failing to write it loses nothing else, so it warns.
  std::string report_path;
  try {
    report::RecordRunTimes(c.in.workspace, result.stage_times);
    c.report_options.workspace = c.in.workspace;
    report_path = report::WriteWorkspaceReport(c.report_options).html_path;
  } catch (const Error& e) {
    LOG_WARNING << "no report.html: " << e.what();
  }
  LOG_INFO << "Done in " << FormatDuration(total.ElapsedSeconds()) << ". Outputs in " << c.in.workspace << ":";
  LOG_INFO << "  sparse/ (COLMAP model), depth_maps/, confidence_maps/, previews/, stereo/ (COLMAP format)";
  LOG_INFO << "  fused.ply" << (c.no_mesh ? "" : ", meshed-poisson.ply, meshed-poisson.obj")
           << ", depth_summary.json, fusion_summary.json";
  if (!report_path.empty()) {
    LOG_INFO << "  report.html: open it in a browser (" << report_path << ")";
  }
  return EXIT_SUCCESS;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"IGEV-MVS multi-view depth estimation and the reconstruction pipeline"};
  app.require_subcommand(1);
  CommandLine c;
  CLI::App* depth = AddDepthCommand(&app, &c);
  CLI::App* fuse = AddFuseCommand(&app, &c);
  CLI::App* run = AddRunCommand(&app, &c);
  CLI::App* report_cmd = AddReportCommand(&app, &c);
  CLI11_PARSE(app, argc, argv);
  const int code = igev::apps::RunReportingErrors("igev_mvs", [&] {
    if (depth->parsed() || fuse->parsed()) {
      if (c.in.workspace.empty() && c.in.dtu.empty()) throw Error("give --workspace or --dtu");
    }
    if (depth->parsed()) {
      ResolveWeights(c.depth_options);
      const mvs::MvsScene scene = LoadScene(c.in, c.scene_options);
      LOG_INFO << scene.views.size() << " views, " << scene.problems.size() << " with sources and a depth range";
      const auto results = mvs::RunDepthEstimationOnAllRanks(scene, OutDir(c.in), c.depth_options, cluster::World());
      return mvs::LogDepthResults(results) == static_cast<int>(results.size()) && !results.empty() ? EXIT_FAILURE
                                                                                                 : EXIT_SUCCESS;
    }
    if (fuse->parsed()) {
      const mvs::MvsScene scene = LoadScene(c.in, c.scene_options);
      // Under mpirun the reference views are split over the ranks (fusion.h); rank 0 writes the files.
      mvs::FuseDepthOutputs(scene, OutDir(c.in),
                            ResolveFusionOptions(c.fusion_flags, c.in.dtu.empty(), c.fusion_options), &cluster::World());
      return EXIT_SUCCESS;
    }
    if (report_cmd->parsed()) {
      c.report_options.workspace = c.in.workspace;
      const report::ReportResult r = report::WriteWorkspaceReport(c.report_options);
      LOG_INFO << "Open " << r.html_path << " in a browser (" << report::FormatBytes(r.total_bytes) << ")";
      return EXIT_SUCCESS;
    }
    return run->parsed() ? RunWholeJob(c) : EXIT_SUCCESS;
  });
  // A rank that stops early would leave the others waiting in a collective: end the whole job.
  if (code != EXIT_SUCCESS && cluster::World().size() > 1) cluster::World().Abort(code);
  return code;
}
