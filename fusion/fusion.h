// Depth-map fusion into a coloured point cloud with normals (no LibTorch).
//
// Two filters, both on the same reprojection test (fusion/consistency.h): every reference pixel is
// back-projected with its depth, projected into each source view, the source depth is sampled there
// (bilinear, like cv2.remap) and the point is brought back into the reference view; the test looks at
// the pixel distance and the relative depth difference of that round trip.
//  * kDynamic: IGEV-MVS evaluate_mvs.py `filter_depth`, reproduced exactly: graded levels
//    i = 2..10 with tolerances i / (4·10^t) px and i / (1300·10^t) relative; a pixel is kept when,
//    for some i, at least i sources pass level i; one global t per scene found by a 10-round binary
//    search on [-2, 2] so that the mean kept ratio over the views is about 0.25 (>= 0.25 -> stricter).
//    Depth = mean of the reference depth and the reprojected depths passing level 10; colour = the
//    reference pixel. The authors' thresholds geo_pixel_thres / geo_depth_thres / photo_thres /
//    geo_mask_thres are parsed but unused by that script. Ours, optional: a floor under t (the
//    search interval's lower end) and a confidence test after the search (dynamic_min_confidence);
//    see RealSceneFusionDefaults. Both modes: an optional texture test (min_texture).
//  * kFixed: MVSNet / IterMVS / PatchmatchNet eval.py: a source is consistent when the distance is
//    < geo_pixel_thres and the relative depth error < geo_depth_thres; a pixel is kept when at least
//    geo_mask_thres sources are consistent and (if the view has a confidence map) its confidence is
//    > photo_thres. Depth = mean over the reference and the consistent sources.
//
// Memory: depth maps are read through an LRU cache (ViewCache) bounded by count and bytes, so a scene
// of hundreds of views holds only the cache plus one reference view and its <= 10 sources. Cameras
// (a few hundred bytes each) are all kept. The output cloud itself is held until it is written.
//
// The dynamic search and its cost (DynamicSearch): the authors recompute every reprojection in each
// of the 10 rounds. Because every threshold decreases monotonically in t and the search only visits
// the 1023 dyadic values t = -2 + k/256, one pass can record, per pixel, the largest k at which it is
// kept (DynamicGrid::CriticalIndex; a 1024-bin histogram per view: 8 KiB, independent of the image
// size). The 10 rounds are then replayed on the histograms with the same float comparisons, and a
// second pass writes the outputs at the final t: 2 passes over the reprojections instead of 10, with
// identical results (the output pass re-checks each view's count against the histogram; the tests
// compare both modes bit for bit). The alternative of caching per-view reprojections between rounds
// would cost ~16 bytes per pixel and source (~290 MB per 1600x1152 view with 10 sources), i.e. not
// bounded for hundreds of views; the histogram costs nothing (timings: docs/benchmarks.md, "Fusion:
// the one-pass search"). kRecompute runs the authors' literal 10 passes (kept for verification).
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "cluster/mpi_world.h"
#include "fusion/fusion_input.h"
#include "fusion/view_cache.h"
#include "io/point_cloud.h"

namespace igev::fusion {

enum class FusionMode {
  kDynamic,  // IGEV-MVS evaluate_mvs.py filter_depth (the default: what reproduces the paper's DTU numbers)
  kFixed,    // MVSNet / IterMVS / PatchmatchNet fixed thresholds
};

enum class DynamicSearch {
  kOnePass,    // histogram of per-pixel critical t, then one output pass (identical result, ~5x faster)
  kRecompute,  // the authors' 10 full passes
};

struct FusionOptions {
  FusionMode mode = FusionMode::kDynamic;

  // ---- dynamic mode (evaluate_mvs.py filter_depth) ----
  // Mean kept-pixel ratio the search aims at: `if np.mean(geo_mask_all) >= 0.25: thre_left = thre`.
  double dynamic_target_ratio = 0.25;
  // Binary-search rounds (`tot_iter = 10`); only the last round writes outputs. 1..16.
  int dynamic_rounds = 10;
  // Search interval of t = log10 of the threshold scale (`thre_left = -2`, `thre_right = 2`).
  double dynamic_log_scale_min = -2.0;
  double dynamic_log_scale_max = 2.0;
  DynamicSearch dynamic_search = DynamicSearch::kOnePass;
  // If set, skip the search and filter at this t (one pass).
  std::optional<double> dynamic_log_scale;
  // > 0: after the search, also drop pixels whose confidence is <= this (views with a confidence map
  // only). The search, as the authors', sees the geometric test alone, so t does not change. 0: off,
  // the authors' filter. In [0, 1).
  double dynamic_min_confidence = 0;

  // ---- fixed mode (IterMVS eval.py; the IGEV evaluate_mvs.py flags have the same defaults) ----
  // Maximum round-trip reprojection error in pixels (`--geo_pixel_thres 1`).
  double geo_pixel_thres = 1.0;
  // Maximum relative depth difference |d_reproj - d| / d (`--geo_depth_thres 0.01`).
  double geo_depth_thres = 0.01;
  // Minimum number of consistent source views. Per dataset in IterMVS / evaluate_mvs.py:
  // DTU 4, Tanks and Temples 5-6 (per scene), ETH3D 1-2, custom 3 (the default here); PatchmatchNet
  // uses 3 (DTU), 2 (ETH3D), 5 (T&T, custom).
  int geo_mask_thres = 3;
  // Confidence must be > photo_thres where a view has a confidence map (`--photo_thres 0.3`;
  // PatchmatchNet: 0.8 DTU, 0.6 ETH3D, 0.8 T&T, 0.5 custom). Views without one skip this test.
  double photo_thres = 0.3;

  // ---- common ----
  // > 0: after the geometric (and confidence) test, also drop pixels whose reference image is flat:
  // the standard deviation of its grey levels (0-255, at the depth map's size) over a
  // texture_window x texture_window neighbourhood is below this. Such pixels carry no matching
  // signal (the black backdrop of the Middlebury temple: two thirds of each view have a 15x15
  // deviation below 1), so their depths are guesses. 0: off (the authors'). >= 0.
  double min_texture = 0;
  int texture_window = 15;  // odd, >= 3

  // Sources used per reference view, in pair order. The dynamic filter is defined for at most 10
  // (the authors' code crashes beyond); longer lists are cut to the first max_source_views with a
  // warning. 1..10.
  int max_source_views = 10;
  // A view whose depth map, image or camera is missing or corrupt is skipped with a warning naming
  // the file (and dropped from other views' sources). false: throw instead.
  bool skip_bad_views = true;
  // LRU cache of depth (and confidence) maps: at most this many views and bytes.
  int max_cached_views = 32;
  int64_t max_cache_bytes = int64_t{2} << 30;
  // Worker threads over row blocks of a reference view (<= 0: all cores).
  int num_threads = 0;
  // Rows per block of work (memory per block ~ rows * width * sources * 16 bytes).
  int block_rows = 32;
  // Normals from the fused depth map of each reference view: cross product of the central differences
  // of the back-projected neighbours that are also kept (one-sided at mask borders), oriented towards
  // the reference camera. A neighbour whose depth differs by more than this fraction is not used;
  // without usable neighbours the normal is the direction to the camera.
  bool estimate_normals = true;
  double normal_max_depth_jump = 0.05;

  bool Check() const;
  void Print() const;
  // Whether the filter reads confidence maps (fixed mode, or the dynamic confidence test).
  bool UsesConfidence() const { return mode == FusionMode::kFixed || dynamic_min_confidence > 0; }
};

// The fusion's limits for real scenes (COLMAP workspaces: `igev_mvs run|fuse`, `igev_fuse
// --workspace`); the DTU layout keeps the authors' filter. The authors' search loosens the thresholds
// until about 25% of all pixels pass, whatever the network's certainty. That suits DTU, whose objects
// fill the views, but on a real scene with textureless or reflective surroundings (the statue of
// ../shared/data stands on white paper on a glass table) the quarter is filled with confident-looking
// wrong depths. So here t stays >= -0.5 (tolerances at most ~3x the authors' base i/4 px and i/1300,
// instead of 100x), a pixel must also have confidence > 0.9, and its image must not be flat to within
// one grey level (min_texture; the temple's black backdrop). What they remove on the statue and the
// temple, and cost in recall on the demo: docs/benchmarks.md, "Fusion: the real-scene limits". The
// texture window is 15x15 so that it sees the edges of small flat-coloured patches (a 7x7 one punched
// holes in the demo floor's discs), while large flat areas like the temple's backdrop still fail it.
struct RealSceneFusionDefaults {
  static constexpr double kMinLogScale = -0.5;
  static constexpr double kMinConfidence = 0.9;
  static constexpr double kMinTexture = 1.0;
};
// The limits a command line may give; NaN = not given.
struct FusionLimits {
  double min_log_scale = std::numeric_limits<double>::quiet_NaN();   // dynamic_log_scale_min
  double min_confidence = std::numeric_limits<double>::quiet_NaN();  // dynamic_min_confidence
  double min_texture = std::numeric_limits<double>::quiet_NaN();     // min_texture
};
// Sets dynamic_log_scale_min, dynamic_min_confidence and min_texture: to the given values where they
// are not NaN, else to RealSceneFusionDefaults for a COLMAP workspace (real photos), else (the
// authors' DTU layout) to the authors' (-2, off, off).
void SetFusionLimits(FusionOptions* options, bool colmap_workspace, const FusionLimits& given);

struct ViewFusionStats {
  int id = -1;
  std::string name;
  int width = 0;   // depth-map size
  int height = 0;
  int num_sources = 0;  // sources actually used
  int64_t kept = 0;     // kept pixels = points contributed
  int64_t geo_kept = 0;  // pixels passing the geometric test (= kept unless a confidence or texture test drops some)
  double kept_ratio = 0;
  bool fused = false;   // false: skipped (see `skipped`), or not a reference (no sources)
  std::string skipped;  // why, when skipped
};

struct SearchRound {
  double log_scale = 0;        // t of the round
  double mean_kept_ratio = 0;  // over the reference views
};

struct FusionSummary {
  std::string mode;                  // "dynamic" or "fixed"
  std::string dynamic_search;        // "one_pass", "recompute" or "given"
  double log_scale = std::numeric_limits<double>::quiet_NaN();  // final t (dynamic)
  std::vector<SearchRound> rounds;
  std::vector<ViewFusionStats> views;  // one per input view, input order
  int num_reference_views = 0;
  int64_t num_points = 0;
  double mean_kept_ratio = 0;
  double seconds = 0;
  int passes = 0;  // full passes over the reprojections
  ViewCacheStats cache;  // several ranks: counts summed over them, peaks of the largest
  int num_ranks = 1;     // processes that shared the work (cluster/mpi_world.h)
};

struct FusionResult {
  io::PointCloud cloud;
  FusionSummary summary;
};

// Fuses the views. Points come view by view (input order), pixels row-major, as the authors' PLY.
// If mask_dir is non-empty, writes <mask_dir>/<name>_geo.png and <name>_final.png (0/255, atomic)
// per reference view. Throws igev::Error on invalid options and DataError on bad input that cannot
// be skipped (e.g. no usable reference view).
// With a `group` of several ranks (cluster/mpi_world.h; every rank calls this with the same input),
// the reference views are split over the ranks (AssignByCost, by pixels x sources), each rank's
// view cache holds only what its views need, the dynamic search's per-view counts are summed over
// the ranks so that every rank takes the same steps, and rank 0 returns the cloud of a one-process
// run, point for point and in its order (the other ranks an empty cloud); the summary is the same
// on every rank. Rank 0 holds the whole cloud at the end, as one process does.
FusionResult FuseDepthMaps(const FusionInput& input, const FusionOptions& options,
                           const std::string& mask_dir = "", cluster::ProcessGroup* group = nullptr);

// JSON: options, chosen t, rounds, per-view kept counts, totals, cache statistics (atomic write).
void WriteFusionSummaryJson(const std::string& path, const FusionSummary& summary, const FusionOptions& options);

// Fuses and writes <output_dir>/fused.ply (or `ply_path` if given; binary PLY with x y z, normals,
// RGB), <output_dir>/mask/, <output_dir>/fusion_summary.json and <output_dir>/fused_preview.png
// (fusion/cloud_render.h; skipped with a warning if it cannot be rendered).
// With a `group` of several ranks, only rank 0 writes these files (each rank writes its views' masks).
FusionSummary RunFusion(const FusionInput& input, const FusionOptions& options, const std::string& output_dir,
                        const std::string& ply_path = "", cluster::ProcessGroup* group = nullptr);

const char* FusionModeName(FusionMode mode);
FusionMode ParseFusionMode(const std::string& name);  // "dynamic" | "fixed"

}  // namespace igev::fusion
