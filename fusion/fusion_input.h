// What depth-map fusion consumes: an abstract list of views, each with its camera, its reference image,
// its depth map (and optionally a confidence map) and its source views. Fusion never looks at a
// directory layout itself; BuildFusionInputFromDtu() maps the authors' DTU test layout onto it and
// the pipeline (mvs/) builds the same struct from its own workspace.
#pragma once

#include <string>
#include <vector>

#include "io/mvsnet_io.h"

namespace igev::fusion {

// One view. `id` is the view's identifier in `source_ids` (the pair.txt id for MVSNet layouts).
struct FusionView {
  int id = -1;
  // Used in messages, output file names (mask/<name>_geo.png) and the JSON summary.
  std::string name;
  // Reference colours. The image is resized (bilinear, like the authors' cv2.resize) to the depth
  // map's size when the two differ.
  std::string image_path;
  // PFM or COLMAP .bin depth map (io::ReadFloatMap); values <= 0 or non-finite are never kept.
  std::string depth_path;
  // Optional confidence map (same size as the depth map; PFM or .bin). Used only by the fixed mode.
  std::string confidence_path;
  // World-to-camera extrinsic and K. K refers to an image of camera_width x camera_height pixels and
  // is scaled per axis to the depth map's size (no half-pixel terms, like evaluate_mvs.py).
  io::MvsnetCamera camera;
  // Size K refers to; 0 x 0 means "the size of the image file", which is the authors' rule (their
  // cams_1 K is for the original image and they scale it by img_wh / original size).
  int camera_width = 0;
  int camera_height = 0;
  // Source view ids in pair.txt order (best first). Views with no usable source are skipped as
  // references (with a warning) but can still serve as sources of other views.
  std::vector<int> source_ids;
};

struct FusionInput {
  std::vector<FusionView> views;
};

// Where the authors' files are: <scan_dir>/pair.txt, <scan_dir>/cams/ or cams_1/%08d_cam.txt,
// <scan_dir>/images/%08d.{jpg,png}, and <depth_dir>/%08d.pfm (evaluate_mvs.py writes
// <outdir>/<scan>/depth_est/%08d.pfm). Optional <confidence_dir>/%08d.pfm.
struct DtuLayoutOptions {
  std::string scan_dir;
  std::string depth_dir;
  // Empty = no confidence maps.
  std::string confidence_dir;
  // File name pattern of the depth and confidence maps inside their directories (printf, one int).
  std::string depth_pattern = "%08d.pfm";
  bool Check() const;
};

// Reads pair.txt and every referenced cam.txt (throws DataError naming the file when one is missing
// or malformed). Views are listed in pair.txt order, followed by ids that appear only as sources.
// A missing image or depth map is not an error here: fusion warns about it and skips that view.
FusionInput BuildFusionInputFromDtu(const DtuLayoutOptions& options);

}  // namespace igev::fusion
