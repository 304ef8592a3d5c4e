#include "mvs/pipeline/reconstruction.h"

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "mvs/pipeline/depth_summary.h"
#include "mvs/pipeline/fusion_bridge.h"

namespace igev::mvs {

fusion::FusionSummary FuseDepthOutputs(const MvsScene& scene, const std::string& out_dir,
                                       const fusion::FusionOptions& options, cluster::ProcessGroup* group) {
  const bool root = group == nullptr || group->rank() == 0;
  const fusion::FusionInput input =
      BuildFusionInputFromOutputs(scene, out_dir, options.UsesConfidence(), /*remove_stale_temporaries=*/root);
  if (input.views.empty()) throw Error("no depth maps in " + out_dir + " to fuse (run `igev_mvs depth` first)");
  const fusion::FusionSummary summary = fusion::RunFusion(input, options, out_dir, "", group);
  if (root) {
    LOG_INFO << "fused cloud: " << summary.num_points << " points -> " << JoinPath(out_dir, "fused.ply");
  }
  return summary;
}

ReconstructionResult RunReconstruction(const ReconstructionOptions& options) {
  THROW_CHECK(options.stop_after.empty() || options.stop_after == "sparse" || options.stop_after == "depth")
      << "stop_after must be empty, sparse or depth, not '" << options.stop_after << "'";
  ReconstructionResult result;
  Timer stage;
  const auto stage_done = [&](const std::string& name) {
    result.stage_times.push_back({name, stage.ElapsedSeconds()});
    stage.Restart();
  };
  const std::string& ws = options.workspace;

  LogHeading("1/4 COLMAP sparse reconstruction");
  RunColmapSparse(options.images_dir, ws, options.colmap);
  stage_done("COLMAP sparse reconstruction");
  if (options.stop_after == "sparse") {
    LOG_INFO << "Stopped after the sparse reconstruction: " << JoinPath(ws, "sparse");
    return result;
  }

  LogHeading("2/4 IGEV-MVS depth maps");
  const MvsScene scene = LoadColmapScene(ws, options.scene);
  result.depth = RunDepthEstimation(scene, ws, options.depth);
  result.failed_views = LogDepthResults(result.depth);
  stage_done("IGEV-MVS depth maps");
  if (options.stop_after == "depth") {
    LOG_INFO << "Stopped after the depth maps: " << JoinPath(ws, "depth_maps");
    return result;
  }

  LogHeading("3/4 Fusion");
  result.fusion = FuseDepthOutputs(scene, ws, options.fusion);
  result.fused = true;
  stage_done("fusion");
  if (options.mesh_enabled) {
    LogHeading("4/4 Poisson mesh");
    result.mesh = fusion::RunMeshing(JoinPath(ws, "fused.ply"), JoinPath(ws, "meshed-poisson.ply"),
                                     JoinPath(ws, "meshed-poisson.obj"), options.mesh);
    result.meshed = true;
    LOG_INFO << "mesh: " << result.mesh.vertices << " vertices, " << result.mesh.triangles << " triangles";
    stage_done("Poisson mesh");
  }
  return result;
}

}  // namespace igev::mvs
