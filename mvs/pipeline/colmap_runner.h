// Runs the real COLMAP binary (Debian's colmap 3.8, CPU only) for the sparse part of the job:
//   feature_extractor -> exhaustive_matcher | sequential_matcher | (vocab_tree_builder ->
//   vocab_tree_matcher) -> mapper | hierarchical_mapper -> image_undistorter.
// Large scenes (ColmapOptions.large_scene_images and more) get the vocabulary-tree matcher, whose
// tree COLMAP builds from the scene's own features (no download), and the hierarchical mapper,
// which splits the scene into overlapping clusters, maps them in parallel and merges them.
//
// Workspace layout written (what COLMAP users recognise):
//   <workspace>/sparse_distorted/database.db        SIFT features and matches
//   <workspace>/sparse_distorted/vocab_tree.bin     the scene's vocabulary tree (vocab_tree matcher)
//   <workspace>/sparse_distorted/0, 1, ...          mapper models (the largest is used)
//   <workspace>/sparse_distorted/attempt_<k>/       with sfm_attempts > 1: attempt k's database (the
//                                                   features copied, then matched) and mapper models;
//                                                   sparse_distorted/database.db keeps the features only
//   <workspace>/logs/colmap_models.json             every candidate model and the one chosen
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
  // "exhaustive" (small sets), "sequential" (videos, rings), "vocab_tree" (large sets) or "auto":
  // exhaustive below large_scene_images images, vocab_tree from there.
  std::string matcher = "auto";
  // "incremental" (COLMAP's mapper), "hierarchical" (hierarchical_mapper) or "auto": incremental
  // below large_scene_images images, hierarchical from there.
  std::string mapper = "auto";
  // Exhaustive matching grows with the square of the image count (200 images: 19,900 pairs, about
  // an hour of SIFT matching on 2 cores); from here "auto" switches to the large-scene steps.
  int large_scene_images = 200;
  int hierarchical_leaf_images = 500;     // hierarchical_mapper --leaf_max_num_images (COLMAP default)
  std::string camera_model = "SIMPLE_RADIAL";  // COLMAP's default for unknown cameras
  bool single_camera = true;              // all images from one camera (typical for a capture)
  int sift_max_image_size = 1600;         // SiftExtraction.max_image_size (COLMAP default 3200; CPU speed)
  int sift_max_num_features = 8192;       // SiftExtraction.max_num_features (COLMAP default 8192)
  int undistort_max_image_size = -1;      // image_undistorter --max_image_size (-1 keeps the size)
  int num_threads = -1;                   // -1: all cores
  // Matching + mapping runs. COLMAP's RANSAC in match verification is seeded per worker thread from
  // the clock, so matches (and with them the mapper's initial pair and the poses) differ from run to
  // run; on weakly textured scenes a run now and then places some cameras wrongly (and it then
  // triangulates fewer points). With k > 1 attempts the best model is kept (ChooseSparseModel).
  int sfm_attempts = 1;
  bool overwrite = false;                 // rerun steps even if their marker exists
  bool Check() const;
};

// What a candidate mapper model offers, for choosing among attempts.
struct SparseModelSummary {
  std::string path;
  int attempt = 1;
  size_t registered_images = 0;
  size_t points = 0;
  double mean_reprojection_error = 0;  // pixels, mean over the points
  double mean_track_length = 0;
};
// Reads a mapper model folder; registered_images = 0 when it cannot be read.
SparseModelSummary SummarizeSparseModel(const std::string& model_dir, int attempt);
// Index of the best candidate: the most registered images, then the most 3-D points, then the
// lowest mean reprojection error; -1 if none registered an image.
int ChooseSparseModel(const std::vector<SparseModelSummary>& candidates);

// The matcher and mapper that `options` choose for a scene of `num_images` images ("auto" resolved).
std::string ResolveMatcher(const ColmapOptions& options, int num_images);
std::string ResolveMapper(const ColmapOptions& options, int num_images);

// Image files (by extension) directly in `dir`.
int CountImageFiles(const std::string& dir);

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
