// Maps the depth estimator's output folder (depth_outputs.h) onto fusion's FusionInput.
#pragma once

#include <string>

#include "fusion/fusion_input.h"
#include "mvs/pipeline/mvs_scene.h"

namespace igev::mvs {

// One FusionView per view of `scene` that has a depth map in `out_dir` (views without one are left
// out with a warning, so fusion works on what was computed). Cameras come from <out>/cams (K at the
// depth-map size), images from the scene, sources from the scene's problems (pair order, all of
// them, at most 10). With use_confidence, confidence maps are attached (fixed-threshold mode).
// It first removes the temporaries a killed run left in `out_dir`, unless told not to (the ranks of
// a job other than rank 0: on a cluster, another node's live temporaries would look stale).
fusion::FusionInput BuildFusionInputFromOutputs(const MvsScene& scene, const std::string& out_dir,
                                                bool use_confidence, bool remove_stale_temporaries = true);

}  // namespace igev::mvs
