// The whole job as one library call: images -> COLMAP sparse model -> IGEV-MVS depth maps ->
// fusion -> Poisson mesh, in a workspace laid out as COLMAP's (colmap_runner.h, depth_outputs.h).
// `igev_mvs run` is this call plus flag parsing and the report page; `igev_mvs depth` / `fuse` use
// its stages alone. Every stage resumes: COLMAP's steps by their markers, depth maps that exist are
// skipped, fusion and meshing are rerun (they are quick beside the rest).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "cluster/mpi_world.h"
#include "fusion/fusion.h"
#include "fusion/meshing.h"
#include "mvs/pipeline/colmap_runner.h"
#include "mvs/pipeline/depth_estimator.h"
#include "mvs/pipeline/mvs_scene.h"

namespace igev::mvs {

struct ReconstructionOptions {
  std::string images_dir;           // the input photos (not <workspace>/images)
  std::string workspace;            // created or resumed
  ColmapOptions colmap;
  SceneOptions scene;               // view selection and depth ranges from the sparse model
  DepthEstimatorOptions depth;      // weights given (the caller resolves the default model)
  fusion::FusionOptions fusion;     // as the caller wants it (e.g. SetFusionLimits for a workspace)
  fusion::MeshingOptions mesh;
  bool mesh_enabled = true;         // false: stop after fusion
  std::string stop_after;           // "" (everything), "sparse" or "depth"
};

struct ReconstructionResult {
  std::vector<std::pair<std::string, double>> stage_times;  // stage name, wall seconds, in order
  std::vector<ViewDepthResult> depth;                         // empty if stopped after sparse
  int failed_views = 0;
  bool fused = false;
  fusion::FusionSummary fusion;
  bool meshed = false;
  fusion::MeshingStats mesh;
};

// Runs the stages in order (ReconstructionOptions.stop_after ends it early). Throws igev::Error (or
// DataError naming the file) when a stage cannot run: COLMAP fails, no view gets a depth map, no
// view can be fused.
ReconstructionResult RunReconstruction(const ReconstructionOptions& options);

// Fuses the depth outputs in `out_dir` of `scene` into <out_dir>/fused.ply (fusion::RunFusion),
// on all ranks of `group` (null: this process alone). Throws igev::Error if there are none.
fusion::FusionSummary FuseDepthOutputs(const MvsScene& scene, const std::string& out_dir,
                                       const fusion::FusionOptions& options, cluster::ProcessGroup* group = nullptr);

}  // namespace igev::mvs
