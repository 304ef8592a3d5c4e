// Runs the real COLMAP binary (Debian's colmap 3.8, CPU only) for the sparse part of the job:
//   feature_extractor -> exhaustive_matcher | sequential_matcher -> mapper -> image_undistorter.
//
// Workspace layout written (what COLMAP users recognise):
//   <workspace>/sparse_distorted/database.db        SIFT features and matches
//   <workspace>/sparse_distorted/0, 1, ...          mapper models (the largest is used)
//   <workspace>/images/, <workspace>/sparse/        undistorted images + PINHOLE model (image_undistorter)
//   <workspace>/stereo/                             COLMAP's dense folders (created by image_undistorter)
//   <workspace>/logs/colmap_<step>.log              each step's full output
// Each step leaves a marker <workspace>/logs/colmap_<step>.done after it succeeds, so a rerun skips it
// (resume); --overwrite removes the markers.
#pragma once

#include <string>
#include <vector>

namespace igev::mvs {

struct ColmapOptions {
  std::string colmap_binary = "colmap";   // name on PATH or absolute path
  std::string matcher = "exhaustive";     // "exhaustive" (small sets) or "sequential" (videos, rings)
  std::string camera_model = "SIMPLE_RADIAL";  // COLMAP's default for unknown cameras
  bool single_camera = true;              // all images from one camera (typical for a capture)
  int sift_max_image_size = 1600;         // SiftExtraction.max_image_size (COLMAP default 3200; CPU speed)
  int sift_max_num_features = 8192;       // SiftExtraction.max_num_features (COLMAP default 8192)
  int undistort_max_image_size = -1;      // image_undistorter --max_image_size (-1 keeps the size)
  int num_threads = -1;                   // -1: all cores
  bool overwrite = false;                 // rerun steps even if their marker exists
  bool Check() const;
};

// Runs the four steps on `image_dir`, writing into `workspace` (layout above). Throws igev::Error
// naming the failed step, its exit code and the last lines of its log. Returns the path of the
// undistorted workspace model (<workspace>/sparse).
std::string RunColmapSparse(const std::string& image_dir, const std::string& workspace, const ColmapOptions& options);

// Runs `argv` (argv[0] looked up on PATH), appending stdout+stderr to `log_path`; returns the exit
// code (or 128 + signal). Throws igev::Error if the program cannot be started.
int RunProcess(const std::vector<std::string>& argv, const std::string& log_path);

// True if the colmap binary can be run (`colmap help` exits 0).
bool ColmapAvailable(const std::string& colmap_binary = "colmap");

}  // namespace igev::mvs
