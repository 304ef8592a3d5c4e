// The per-pixel geometry of multi-view depth consistency, written to reproduce IGEV-MVS
// evaluate_mvs.py (reproject_with_depth / check_geometric_consistency) operation by operation,
// including where numpy works in float32 and where it silently promotes to float64:
//   * cam.txt values are read as float32; K is scaled per axis in float32; inverses and the 4x4
//     relative poses are float32 matrices (np.linalg.inv / np.matmul of float32 arrays);
//   * the back-projection K^-1 [x, y, 1] d runs in float64 (int64 pixel grid times float32 depth);
//   * the source coordinates are cast to float32 for cv2.remap (INTER_LINEAR, constant-0 border; we
//     call cv::remap itself, so its 1/32-pixel fixed-point weights are reproduced);
//   * the second back-projection uses the float64 source coordinates, depth_reproj and the
//     reprojected x, y are cast to float32, dist is float64 and the relative depth error float32.
#pragma once

#include <Eigen/Core>
#include <vector>

#include <opencv2/core.hpp>

#include "io/mvsnet_io.h"

namespace igev::fusion {

// A camera at depth-map resolution. Every matrix entry is a float32 value stored in a double.
struct FusionCamera {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d K_inv = Eigen::Matrix3d::Identity();
  Eigen::Matrix4d cam_from_world = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  int width = 0;   // depth-map size
  int height = 0;
};

// Scales K (given for a camera_width x camera_height image) per axis to the depth map's size:
// row 0 times depth_width / camera_width and row 1 times depth_height / camera_height, as the authors'
// `ref_intrinsics[0] *= img_wh[0] / original_w`. Throws if the extrinsic is not invertible.
FusionCamera MakeFusionCamera(const io::MvsnetCamera& camera, int camera_width, int camera_height,
                              int depth_width, int depth_height);

// The two relative poses of a pair, float32-rounded like np.matmul on float32 arrays.
struct PairTransform {
  Eigen::Matrix4d src_from_ref;  // E_src · E_ref^-1
  Eigen::Matrix4d ref_from_src;  // E_ref · E_src^-1
};
PairTransform MakePairTransform(const FusionCamera& ref, const FusionCamera& src);

// reproject_with_depth + the error terms of check_geometric_consistency for rows
// [row_begin, row_end) of the reference depth map, pixel (x, y) at index (y - row_begin) * W + x.
struct PairGeometry {
  std::vector<double> dist;          // |xy_reproj - (x, y)| in pixels (float64), NaN possible
  std::vector<float> rel;            // |depth_reproj - d_ref| / d_ref (float32), NaN/inf possible
  std::vector<float> depth_reproj;   // z of the point brought back into the reference camera
};
void ComputePairGeometry(const cv::Mat& ref_depth, const FusionCamera& ref, const cv::Mat& src_depth,
                         const FusionCamera& src, const PairTransform& pair, int row_begin, int row_end,
                         PairGeometry* geometry);

// The graded thresholds of the dynamic filter at log10 scale t: thre1 = 10^t * 4 and
// thre2 = 10^t * 1300 (evaluate_mvs.py filter_depth); level i in 2..10 passes when
// dist < i / thre1 (float64 compare) and rel < float32(i / thre2) (numpy compares a float32 array
// with a Python float in float32).
struct DynamicThresholds {
  double pixel[11] = {};  // index = level i
  float depth[11] = {};
  bool Pass(int level, double dist, float rel) const { return dist < pixel[level] && rel < depth[level]; }
};
DynamicThresholds MakeDynamicThresholds(double log_scale);

constexpr int kDynamicMinLevel = 2;
constexpr int kDynamicMaxLevel = 10;
// The authors' level list has 9 entries (i = 2..10); more than 10 sources would index past it.
constexpr int kDynamicMaxSources = 10;

// The pixel-keeping rule of the dynamic filter given, per source, the smallest passing level
// (kDynamicMaxLevel + 1 = none): kept iff for some i in 2..num_sources, at least i sources pass at
// level i. (The authors' extra "sum10 >= n" term, n = 1 + #sources, can never hold.)
bool DynamicKeep(const int* min_level_per_source, int num_sources);

// A binary search of `rounds` rounds on [lo, hi] only ever visits the 2^rounds - 1 midpoints of its
// bisection tree (for the authors' [-2, 2] and 10 rounds: t = -2 + k / 256, k = 1..1023). Index them
// k = 1..steps-1 in increasing t (the values are computed with the same (l + r) / 2 as the search).
// Every threshold decreases in t, so whether a pixel is kept is monotone in k: it is kept exactly for
// k <= CriticalIndex. That lets the whole search run from one pass over the views (see fusion.h,
// DynamicSearch::kOnePass).
class DynamicGrid {
 public:
  DynamicGrid(double lo, double hi, int rounds);
  int steps() const { return steps_; }
  double LogScale(int k) const { return values_[k]; }
  const DynamicThresholds& Thresholds(int k) const { return thresholds_[k]; }
  // The largest k in 1..steps-1 at which a pixel with these per-source errors is kept by the dynamic
  // rule (DynamicKeep at Thresholds(k)), or 0 if none. Estimated in closed form (level i passes at t
  // about when max(4 dist, 1300 rel) * 10^t < i), then settled with the exact test.
  int CriticalIndex(const double* dist, const float* rel, int num_sources) const;
  // The exact test at grid index k.
  bool KeptAt(int k, const double* dist, const float* rel, int num_sources) const;

 private:
  void Fill(double l, double r, int kl, int kr);
  int steps_;
  double lo_, hi_;
  std::vector<double> values_;                 // values_[k], k = 1..steps-1
  std::vector<DynamicThresholds> thresholds_;  // thresholds_[k]
};

// numpy's pairwise summation (np.add.reduce on float64), used so that the mean kept ratio compared
// with 0.25 is bit-identical to np.mean(geo_mask_all).
double NumpyPairwiseSum(const double* values, size_t n);

}  // namespace igev::fusion
