// The MVS problems of a scene: calibrated views plus, per reference view, its source views and depth
// range. Built from either input the pipeline accepts:
//   A. a COLMAP workspace: images/ + an undistorted sparse model (sparse/ or sparse/0, PINHOLE or
//      SIMPLE_PINHOLE cameras; run image_undistorter or RunColmapSparse first for distorted models),
//      with sources from the MVSNet view-selection score and depth ranges from the sparse points;
//   B. the authors' DTU test layout: images/%08d.jpg, cams/ or cams_1/%08d_cam.txt, pair.txt, with
//      the depth range of each cam file and the sources of pair.txt (in file order).
// Views are indexed 0..N-1 (the DTU/MVSNet view ids); for COLMAP input they follow image-name order.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "io/multibaseline.h"
#include "mvs/pipeline/view_selection.h"

namespace igev::mvs {

struct MvsView {
  int index = 0;                 // 0..N-1
  std::string name;              // image file name (COLMAP) or "%08d" (DTU)
  std::string image_path;        // absolute or workspace-relative path of the image
  int width = 0;                 // original image size (K refers to this size)
  int height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix4d world_to_cam = Eigen::Matrix4d::Identity();
};

struct MvsProblem {
  int ref = 0;                   // index into MvsScene::views
  std::vector<int> sources;      // indices into MvsScene::views, best first
  std::vector<double> scores;    // one per source (view-selection score or pair.txt score)
  double depth_min = 0;          // metric depth range sampled by the network
  double depth_max = 0;
};

struct MvsScene {
  std::vector<MvsView> views;
  std::vector<MvsProblem> problems;     // one per reference view that has sources and a depth range
  std::vector<std::string> warnings;    // views left out, and why (also logged)
  // pair.txt of the scene (ids = view indices), for the fusion and for users.
  std::vector<io::ViewPair> Pairs() const;
};

struct SceneOptions {
  ViewSelectionOptions view_selection;
  DepthRangeOptions depth_range;
  // Overrides the per-view depth range for every view when both are > 0.
  double depth_min_override = 0;
  double depth_max_override = 0;
  bool Check() const;
};

// Input A. `workspace` holds images/ and sparse/ (or sparse/0). Throws DataError for a missing or
// distorted model, images missing on disk, or images whose size differs from their camera.
MvsScene LoadColmapScene(const std::string& workspace, const SceneOptions& options);

// Input B. Throws DataError naming the cam file / pair.txt on bad input.
MvsScene LoadDtuScene(const std::string& scan_dir, const SceneOptions& options);

// A rectified multi-baseline set (io/multibaseline.h) as calibrated views: one pinhole camera of
// focal length `focal` with the principal point at the image centre, view k at x = k (baseline 1
// per step, no rotation), and one problem, the reference view, with every other view as a source,
// nearest first (at equal distance the right one, +x, first) and the depth range
// [depth_min, depth_max].
MvsScene MultiBaselineScene(const io::MultiBaselineSet& set, double focal, double depth_min, double depth_max);

// Network input size for an image of width x height: both multiples of 32. With explicit
// width/height (> 0) those are rounded to the nearest multiple of 32 (at least 32); otherwise the
// image is scaled so that its longer side is at most max_image_size (never upscaled), then by
// `scale` (> 1 enlarges: more pixels per unit of disparity), then each side rounded down to a
// multiple of 32. The aspect ratio changes by at most 31 px per side; intrinsics are scaled per axis
// accordingly (ScaleIntrinsics), as the authors' loaders do.
struct WorkingSize {
  int width = 0;
  int height = 0;
};
WorkingSize ComputeWorkingSize(int width, int height, int max_image_size, int fixed_width = 0, int fixed_height = 0,
                               double scale = 1.0);

// K for an image resized from (width, height) to (new_width, new_height): row 0 scaled by
// new_width/width, row 1 by new_height/height, without half-pixel terms (the authors' convention).
Eigen::Matrix3d ScaleIntrinsics(const Eigen::Matrix3d& K, int width, int height, int new_width, int new_height);

}  // namespace igev::mvs
