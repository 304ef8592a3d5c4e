// The scene of igev_bench_fusion: four spheres on a checkered floor seen by num_views cameras on
// five interleaved rings (golden-angle azimuths, so the first N views of any N cover the ring
// evenly), with exact depth plus 0.1% noise. Written as
//   images/%08d.png, depth/%08d.pfm   per view
//   cams.txt      one view per line: id, K (3x3, row-major), world-to-camera extrinsic (4x4, row-major)
//   sources.txt   one view per line: id, then the 40 nearest camera centres among all views
// The reader is apps/bench_fusion.cc (LoadInput). No LibTorch, no Embree.
#pragma once

#include <string>

namespace igev::synthetic {

struct FusionBenchSceneOptions {
  std::string dir;
  int num_views = 500;
  int width = 160;
  int height = 128;
};

void GenerateFusionBenchScene(const FusionBenchSceneOptions& options);

}  // namespace igev::synthetic
