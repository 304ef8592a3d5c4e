#include "mvs/pipeline/fusion_bridge.h"

#include <algorithm>
#include <fstream>

#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/depth_io.h"
#include "io/mvsnet_io.h"
#include "mvs/pipeline/depth_outputs.h"

namespace igev::mvs {
namespace {

// Width and height from a PFM header ("Pf\nW H\n..."), without reading the data: a corrupt body
// is then reported by the fusion, which skips that view by name.
bool ReadPfmSize(const std::string& path, int* width, int* height) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  return static_cast<bool>(in >> magic >> *width >> *height) && (magic == "Pf" || magic == "PF") && *width > 0 &&
         *height > 0;
}

}  // namespace

fusion::FusionInput BuildFusionInputFromOutputs(const MvsScene& scene, const std::string& out_dir,
                                                bool use_confidence, bool remove_stale_temporaries) {
  if (remove_stale_temporaries) RemoveStaleTemporaries(out_dir);  // fused.ply, masks and summaries of a killed fusion
  fusion::FusionInput input;
  std::vector<std::vector<int>> sources(scene.views.size());
  for (const MvsProblem& p : scene.problems) {
    sources[p.ref] = std::vector<int>(p.sources.begin(), p.sources.begin() + std::min<size_t>(p.sources.size(), 10));
  }
  for (const MvsView& view : scene.views) {
    if (view.image_path.empty()) continue;  // an id no pair list mentions (DTU layout)
    const ViewOutputPaths paths = MakeViewOutputPaths(out_dir, view.name);
    if (!FileExists(paths.depth_pfm) || !FileExists(paths.cam_txt)) {
      LOG_WARNING << "fusion: view " << view.name << " has no depth map in " << out_dir << ", left out";
      continue;
    }
    fusion::FusionView fv;
    fv.id = view.index;
    fv.name = ViewStem(view.name);
    fv.image_path = view.image_path;
    fv.depth_path = paths.depth_pfm;
    if (use_confidence && FileExists(paths.confidence_pfm)) fv.confidence_path = paths.confidence_pfm;
    fv.camera = io::ReadMvsnetCamera(paths.cam_txt);
    // The cam file's K is for the depth map's size.
    if (!ReadPfmSize(paths.depth_pfm, &fv.camera_width, &fv.camera_height)) {
      LOG_WARNING << "fusion: depth map " << paths.depth_pfm << " of view " << view.name
                  << " has no valid PFM header, left out";
      continue;
    }
    fv.source_ids = sources[view.index];
    input.views.push_back(fv);
  }
  return input;
}

}  // namespace igev::mvs
