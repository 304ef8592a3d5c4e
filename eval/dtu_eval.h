// DTU MVS point-cloud evaluation (accuracy, completeness, overall), computed exactly as the public
// Python port jzhangbs/DTUeval-python computes it, with the visiting order of the radius thinning
// kept deterministic by default. Protocol: ../shared/docs/formats_and_protocols.md section 1.
//
// For one scan, with the prediction P (a point cloud, or a mesh sampled as below):
//  1. Thinning: visit P in input order (or shuffled with a seed); each point still alive removes every
//     later point within `downsample_density` (squared distance <= r^2) -> "down" points.
//  2. In-box: keep down points with BB_min - patch <= X < BB_max + 2*patch on all three axes (the
//     port's bound: `data_down < BB[1:] + patch*2`; BB is cast to float32 first, as the port does).
//  3. Observation mask: voxel v = round_half_even((X - BB_min) / Res) (0-based, np.around); a point is
//     "in obs" when v lies inside the ObsMask grid and ObsMask(v) is true.
//  4. Accuracy = mean of the distances from each in-obs point to its nearest STL point (all of them),
//     over distances < max_dist. Completeness = mean of the distances from each STL point above the
//     plane (P . [X;1] > 0) to its nearest in-box point, over distances < max_dist. Overall = mean of
//     the two. Medians use the same selections.
// Mesh mode (the port's sample_single_tri): for every triangle (v0, v1, v2) with e1 = v1 - v0,
// e2 = v2 - v0 and nonzero |e1 x e2|, thr = density * sqrt(|e1| |e2| / |e1 x e2|), n1 = floor(|e1|/thr),
// n2 = floor(|e2|/thr); the samples are v0 + e1 (i+0.5)/n1 + e2 (j+0.5)/n2 for i in 0..n1, j in 0..n2
// with (i+0.5)/n1 + (j+0.5)/n2 < 1. The cloud is all vertices followed by the samples, triangle by
// triangle.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "eval/mat_reader.h"

namespace igev::io {
struct TriangleMesh;
}

namespace igev::eval {

enum class DtuEvalMode {
  kPcd,   // the prediction file is a point cloud (only its vertices are read)
  kMesh,  // the prediction file is a triangle mesh, sampled at the downsampling density
};
std::string DtuEvalModeName(DtuEvalMode mode);
// Parses "pcd" or "mesh"; throws igev::Error otherwise.
DtuEvalMode ParseDtuEvalMode(const std::string& name);

struct DtuEvalOptions {
  // Radius of the greedy thinning and step of the mesh sampling, mm
  // (DTUeval-python --downsample_density 0.2; MATLAB reducePts_haa dst = 0.2). > 0.
  double downsample_density = 0.2;
  // Margin around the bounding box BB, mm (--patch_size 60). >= 0.
  double patch_size = 60;
  // Distances >= max_dist are dropped from both means, mm (--max_dist 20; MATLAB MaxDist = 20). > 0.
  double max_dist = 20;
  // Distance at which the error colours saturate, mm (--visualize_threshold 10). > 0.
  double visualize_threshold = 10;
  // Point cloud or mesh input (--mode pcd).
  DtuEvalMode mode = DtuEvalMode::kPcd;
  // < 0: visit the prediction in input order (deterministic). >= 0: shuffle it first with this seed
  // (the port shuffles with an unseeded RNG, MATLAB uses randperm); results then vary by ~0.01%.
  int64_t shuffle_seed = -1;
  // Threads for the grid sort and the nearest-neighbour queries. >= 1.
  int num_threads = 2;

  bool Check() const;
  void Print() const;
};

// Ground truth of one scan, in the DTU evaluation layout under `gt_dir`:
//   Points/stl/stl%03d_total.ply, ObsMask/ObsMask%d_10.mat, ObsMask/Plane%d.mat.
struct DtuGroundTruth {
  int scan = 0;
  std::vector<Eigen::Vector3d> stl_points;  // mm, never downsampled (already at 0.2 mm)
  DtuObsMask obs_mask;
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();
};
std::string DtuStlPath(const std::string& gt_dir, int scan);
std::string DtuObsMaskPath(const std::string& gt_dir, int scan);
std::string DtuPlanePath(const std::string& gt_dir, int scan);
// Reads the three files; DataError naming the file on any problem (missing, empty, non-finite...).
// With `allow_missing_plane`, a scan without Plane%d.mat (some non-test scans, e.g. 3) gets
// P = (0, 0, 0, 1), so every STL point counts, as CER-MVS patches the MATLAB code.
DtuGroundTruth ReadDtuGroundTruth(const std::string& gt_dir, int scan, bool allow_missing_plane = false);

// Figures of one scan. Counts follow the stages above.
struct DtuScanMetrics {
  size_t n_input = 0;     // prediction points (mesh mode: vertices + samples)
  size_t n_down = 0;      // after the radius thinning
  size_t n_in_bb = 0;     // down points inside BB - patch .. BB + 2 patch
  size_t n_in_obs = 0;    // in-box points inside the observation mask
  size_t n_gt = 0;        // STL points
  size_t n_gt_above = 0;  // STL points above the plane
  size_t n_acc = 0;       // in-obs points with distance < max_dist (enter the accuracy)
  size_t n_comp = 0;      // above-plane STL points with distance < max_dist (enter the completeness)
  double accuracy = 0;    // mm, mean
  double completeness = 0;
  double overall = 0;     // (accuracy + completeness) / 2
  double accuracy_median = 0;
  double completeness_median = 0;
};

// Per-point results for the error clouds (optional output of EvaluateDtuPoints).
struct DtuEvalDetails {
  std::vector<Eigen::Vector3d> down_points;  // the thinned prediction, in visiting order
  std::vector<double> down_dist;  // per down point: distance to the STL, or -1 if not in obs
  std::vector<double> stl_dist;   // per STL point: distance to the in-box points, or -1 if below
};

// Scores `prediction` (points in mm, DTU world frame) against `gt`. `source` names the prediction in
// error messages. Throws DataError(source) for an empty or non-finite prediction, or when a score is
// undefined (no point in the mask, or every distance >= max_dist).
DtuScanMetrics EvaluateDtuPoints(std::vector<Eigen::Vector3d> prediction, const DtuGroundTruth& gt,
                                 const DtuEvalOptions& options, const std::string& source,
                                 DtuEvalDetails* details = nullptr);

// The port's triangle sampling (see the top of this file): vertices followed by the samples.
std::vector<Eigen::Vector3d> SampleMeshDtu(const io::TriangleMesh& mesh, double density);

// Reads the prediction file as the mode says (mesh mode: DataError if it has no triangles).
std::vector<Eigen::Vector3d> ReadDtuPrediction(const std::string& path, const DtuEvalOptions& options);

// The port's error colours (write_vis_pcd): points without a distance are blue; a distance d gets
// white -> red as a = min(d, threshold) / threshold, i.e. RGB (1, 1-a, 1-a); d >= max_dist is green.
// Converted to 8 bits as Open3D's PLY writer does: round(clamp(c, 0, 1) * 255).
std::array<uint8_t, 3> DtuErrorColor(double dist, double visualize_threshold, double max_dist);

}  // namespace igev::eval
