#include "eval/dtu_eval.h"

#include <algorithm>
#include <cfenv>
#include <cmath>
#include <cstdio>
#include <future>
#include <memory>
#include <numeric>
#include <random>

#include "eval/point_search.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/point_cloud.h"

namespace igev::eval {
namespace {

std::string Format(const char* pattern, int value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), pattern, value);
  return buffer;
}

// Fisher-Yates with a seeded 64-bit Mersenne Twister (deterministic across platforms, unlike
// std::shuffle, whose use of the engine is implementation-defined).
void ShuffleWithSeed(std::vector<Eigen::Vector3d>* points, uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (size_t i = points->size(); i > 1; --i) {
    const size_t j = static_cast<size_t>(rng() % i);
    std::swap((*points)[i - 1], (*points)[j]);
  }
}

}  // namespace

std::string DtuEvalModeName(DtuEvalMode mode) { return mode == DtuEvalMode::kMesh ? "mesh" : "pcd"; }

DtuEvalMode ParseDtuEvalMode(const std::string& name) {
  if (name == "pcd") return DtuEvalMode::kPcd;
  if (name == "mesh") return DtuEvalMode::kMesh;
  THROW_CHECK(false) << "unknown DTU evaluation mode '" << name << "' (expected pcd or mesh)";
  return DtuEvalMode::kPcd;
}

bool DtuEvalOptions::Check() const {
  THROW_CHECK(std::isfinite(downsample_density) && downsample_density > 0) << downsample_density;
  THROW_CHECK(std::isfinite(patch_size) && patch_size >= 0) << patch_size;
  THROW_CHECK(std::isfinite(max_dist) && max_dist > 0) << max_dist;
  THROW_CHECK(std::isfinite(visualize_threshold) && visualize_threshold > 0) << visualize_threshold;
  THROW_CHECK_GE(num_threads, 1);
  return true;
}

void DtuEvalOptions::Print() const {
  LOG_INFO << "DTU evaluation options: mode=" << DtuEvalModeName(mode)
           << " downsample_density=" << downsample_density << " patch_size=" << patch_size
           << " max_dist=" << max_dist << " visualize_threshold=" << visualize_threshold
           << " order=" << (shuffle_seed < 0 ? std::string("input") : "shuffled(seed " + std::to_string(shuffle_seed) + ")")
           << " threads=" << num_threads;
}

std::string DtuStlPath(const std::string& gt_dir, int scan) {
  return JoinPath(gt_dir, Format("Points/stl/stl%03d_total.ply", scan));
}
std::string DtuObsMaskPath(const std::string& gt_dir, int scan) {
  return JoinPath(gt_dir, Format("ObsMask/ObsMask%d_10.mat", scan));
}
std::string DtuPlanePath(const std::string& gt_dir, int scan) {
  return JoinPath(gt_dir, Format("ObsMask/Plane%d.mat", scan));
}

DtuGroundTruth ReadDtuGroundTruth(const std::string& gt_dir, int scan, bool allow_missing_plane) {
  DtuGroundTruth gt;
  gt.scan = scan;
  gt.obs_mask = ReadDtuObsMask(DtuObsMaskPath(gt_dir, scan));
  const std::string plane_path = DtuPlanePath(gt_dir, scan);
  if (allow_missing_plane && !FileExists(plane_path)) {
    LOG_WARNING << plane_path << " does not exist: using P = (0, 0, 0, 1), every STL point counts";
    gt.plane = Eigen::Vector4d(0, 0, 0, 1);
  } else {
    gt.plane = ReadDtuPlane(plane_path);
  }
  gt.stl_points = ToDoublePoints(io::ReadPointCloudPly(DtuStlPath(gt_dir, scan)).points);
  return gt;
}

std::vector<Eigen::Vector3d> SampleMeshDtu(const io::TriangleMesh& mesh, double density) {
  THROW_CHECK(std::isfinite(density) && density > 0) << density;
  std::vector<Eigen::Vector3d> points = ToDoublePoints(mesh.vertices);
  const int64_t num_vertices = static_cast<int64_t>(mesh.vertices.size());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    THROW_CHECK(t.minCoeff() >= 0 && t.maxCoeff() < num_vertices) << "triangle index out of range";
    const Eigen::Vector3d v0 = points[t[0]];
    const Eigen::Vector3d e1 = points[t[1]] - v0;
    const Eigen::Vector3d e2 = points[t[2]] - v0;
    const double l1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    const double l2 = std::sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
    // numpy.cross's component formulas.
    const Eigen::Vector3d cross(e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                                e1[0] * e2[1] - e1[1] * e2[0]);
    const double area2 = std::sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]);
    if (!(area2 > 0)) continue;
    const double thr = density * std::sqrt(l1 * l2 / area2);
    const double n1 = std::floor(l1 / thr);
    const double n2 = std::floor(l2 / thr);
    // (i + 0.5) / n >= 1 for every i when n == 0, so such triangles add nothing (the port divides
    // by max(n, 1e-7) with the same effect).
    if (n1 < 1 || n2 < 1) continue;
    // About half of the (n1+1)(n2+1) grid lands inside the triangle; refuse what cannot be held
    // (the thinning indexes points with 32 bits).
    THROW_CHECK_LT(static_cast<double>(points.size()) + (n1 + 1) * (n2 + 1) / 2, 4e9)
        << "the mesh is too large to sample at density " << density;
    for (double i = 0; i <= n1; ++i) {
      const double a = (i + 0.5) / n1;
      for (double j = 0; j <= n2; ++j) {
        const double b = (j + 0.5) / n2;
        if (!(a + b < 1)) break;  // b grows with j
        points.emplace_back(e1[0] * a + e2[0] * b + v0[0], e1[1] * a + e2[1] * b + v0[1],
                            e1[2] * a + e2[2] * b + v0[2]);
      }
    }
  }
  return points;
}

std::vector<Eigen::Vector3d> ReadDtuPrediction(const std::string& path, const DtuEvalOptions& options) {
  if (options.mode == DtuEvalMode::kPcd) return ToDoublePoints(io::ReadPointCloudPly(path).points);
  const io::TriangleMesh mesh = io::ReadTriangleMeshPly(path);
  if (mesh.triangles.empty()) {
    THROW_DATA_ERROR(path) << "mesh mode needs triangles, the file has only vertices (use mode pcd)";
  }
  return SampleMeshDtu(mesh, options.downsample_density);
}

std::array<uint8_t, 3> DtuErrorColor(double dist, double visualize_threshold, double max_dist) {
  auto to_byte = [](double c) { return static_cast<uint8_t>(std::round(std::clamp(c, 0.0, 1.0) * 255.0)); };
  if (dist < 0) return {0, 0, 255};
  if (dist >= max_dist) return {0, 255, 0};
  const double alpha = std::min(dist, visualize_threshold) / visualize_threshold;
  // R * alpha + W * (1 - alpha)
  return {to_byte(alpha + (1 - alpha)), to_byte(1 - alpha), to_byte(1 - alpha)};
}

namespace {

// Step 1: the prediction after the (optional) seeded shuffle and greedy radius thinning.
std::vector<Eigen::Vector3d> ThinPrediction(std::vector<Eigen::Vector3d> prediction, const DtuEvalOptions& options) {
  if (options.shuffle_seed >= 0) ShuffleWithSeed(&prediction, static_cast<uint64_t>(options.shuffle_seed));
  const std::vector<uint32_t> kept = GreedyRadiusThinning(prediction, options.downsample_density, options.num_threads);
  std::vector<Eigen::Vector3d> down(kept.size());
  for (size_t k = 0; k < kept.size(); ++k) down[k] = prediction[kept[k]];
  return down;
}

// Steps 2 and 3: the thinned points inside the patch-widened bounding box, and those of them inside
// the observation mask (with their positions among the thinned points).
struct MaskedPrediction {
  std::vector<Eigen::Vector3d> in_box, in_obs;
  std::vector<uint32_t> in_obs_down_index;
};

MaskedPrediction MaskPrediction(const std::vector<Eigen::Vector3d>& down, const DtuObsMask& obs, double patch_size) {
  // The port casts BB to float32 and subtracts/adds the (float) patch in float32 before comparing
  // with the float64 points.
  Eigen::Vector3d box_lo, box_hi, bb_min;
  for (int c = 0; c < 3; ++c) {
    const float bb_lo_f = static_cast<float>(obs.bb_min[c]);
    const float bb_hi_f = static_cast<float>(obs.bb_max[c]);
    const float patch_f = static_cast<float>(patch_size);
    box_lo[c] = static_cast<double>(bb_lo_f - patch_f);
    box_hi[c] = static_cast<double>(bb_hi_f + patch_f * 2.0f);
    bb_min[c] = static_cast<double>(bb_lo_f);
  }
  MaskedPrediction out;
  out.in_box.reserve(down.size());
  out.in_obs.reserve(down.size());
  out.in_obs_down_index.reserve(down.size());
  const int saved_rounding = std::fegetround();
  std::fesetround(FE_TONEAREST);  // np.around rounds half to even
  for (size_t k = 0; k < down.size(); ++k) {
    const Eigen::Vector3d& x = down[k];
    if (!((x.array() >= box_lo.array()).all() && (x.array() < box_hi.array()).all())) continue;
    out.in_box.push_back(x);
    int64_t v[3];
    for (int c = 0; c < 3; ++c) v[c] = static_cast<int64_t>(std::nearbyint((x[c] - bb_min[c]) / obs.res));
    if (obs.At(v[0], v[1], v[2])) {
      out.in_obs.push_back(x);
      out.in_obs_down_index.push_back(static_cast<uint32_t>(k));
    }
  }
  std::fesetround(saved_rounding);
  return out;
}

// The STL points above the ground plane, with their indices.
void StlAbovePlane(const DtuGroundTruth& gt, std::vector<Eigen::Vector3d>* above, std::vector<uint32_t>* index) {
  const Eigen::Vector4d& p = gt.plane;
  for (size_t i = 0; i < gt.stl_points.size(); ++i) {
    const Eigen::Vector3d& x = gt.stl_points[i];
    // Summed left to right as numpy's (P * [X;1]).sum(-1).
    const double s = p[0] * x[0] + p[1] * x[1] + p[2] * x[2] + p[3];
    if (s > 0) {
      above->push_back(x);
      index->push_back(static_cast<uint32_t>(i));
    }
  }
}

// The distances below max_dist (the others are dropped, not clamped).
std::vector<double> BelowMaxDist(const std::vector<double>& d, double max_dist) {
  std::vector<double> kept;
  kept.reserve(d.size());
  for (double v : d) {
    if (v < max_dist) kept.push_back(v);
  }
  return kept;
}

}  // namespace

DtuScanMetrics EvaluateDtuPoints(std::vector<Eigen::Vector3d> prediction, const DtuGroundTruth& gt,
                                 const DtuEvalOptions& options, const std::string& source,
                                 DtuEvalDetails* details) {
  options.Check();
  const std::string scan_name = "scan " + std::to_string(gt.scan);
  CheckEvaluatedCloud(prediction, source, "prediction");
  THROW_CHECK(!gt.stl_points.empty()) << scan_name << ": no STL points";
  const DtuObsMask& obs = gt.obs_mask;
  THROW_CHECK_EQ(obs.mask.size(), static_cast<size_t>(obs.dims.cast<int64_t>().prod())) << scan_name;

  DtuScanMetrics m;
  m.n_input = prediction.size();
  m.n_gt = gt.stl_points.size();
  WallCpuTimer timer;

  // The STL KD-tree does not depend on the prediction: build it while the (sequential) thinning runs.
  std::future<std::unique_ptr<NearestNeighborIndex>> stl_index_future = std::async(
      std::launch::async, [&gt] { return std::make_unique<NearestNeighborIndex>(gt.stl_points); });

  // 1. Radius thinning.
  std::vector<Eigen::Vector3d> down = ThinPrediction(std::move(prediction), options);
  m.n_down = down.size();
  LOG_INFO << scan_name << ": thinned " << m.n_input << " -> " << m.n_down << " points (radius "
           << options.downsample_density << ") in " << timer.Format();
  timer.Restart();

  // 2./3. Box and observation mask.
  const MaskedPrediction masked = MaskPrediction(down, obs, options.patch_size);
  m.n_in_bb = masked.in_box.size();
  m.n_in_obs = masked.in_obs.size();
  LOG_INFO << scan_name << ": " << m.n_in_bb << " points in the box, " << m.n_in_obs
           << " in the observation mask (" << timer.Format() << ")";
  timer.Restart();
  if (masked.in_obs.empty()) {
    THROW_DATA_ERROR(source) << "no prediction point falls inside the observation mask of " << scan_name
                             << " (is the cloud in DTU world coordinates, mm?)";
  }

  // 4a. Accuracy: in-obs points to all STL points.
  std::vector<double> d2s;
  {
    const std::unique_ptr<NearestNeighborIndex> stl_index = stl_index_future.get();
    d2s = stl_index->Distances(masked.in_obs, options.num_threads);
  }
  LOG_INFO << scan_name << ": prediction -> STL distances (" << masked.in_obs.size() << " queries, "
           << m.n_gt << " STL points) in " << timer.Format();
  timer.Restart();

  // 4b. Completeness: above-plane STL points to the in-box points.
  std::vector<Eigen::Vector3d> stl_above;
  std::vector<uint32_t> stl_above_index;
  StlAbovePlane(gt, &stl_above, &stl_above_index);
  m.n_gt_above = stl_above.size();
  THROW_CHECK(!stl_above.empty()) << scan_name << ": no STL point lies above the plane";
  std::vector<double> s2d;
  {
    NearestNeighborIndex box_index(masked.in_box);
    s2d = box_index.Distances(stl_above, options.num_threads);
  }
  LOG_INFO << scan_name << ": STL -> prediction distances (" << stl_above.size() << " queries, "
           << masked.in_box.size() << " points) in " << timer.Format();

  // Means and medians over distances < max_dist.
  const std::vector<double> acc = BelowMaxDist(d2s, options.max_dist);
  const std::vector<double> comp = BelowMaxDist(s2d, options.max_dist);
  m.n_acc = acc.size();
  m.n_comp = comp.size();
  if (acc.empty() || comp.empty()) {
    THROW_DATA_ERROR(source) << scan_name << ": every " << (acc.empty() ? "prediction -> STL" : "STL -> prediction")
                             << " distance is >= max_dist " << options.max_dist << ", the score is undefined";
  }
  m.accuracy = NumpyMean(acc);
  m.completeness = NumpyMean(comp);
  m.overall = (m.accuracy + m.completeness) / 2;
  m.accuracy_median = NumpyMedian(acc);
  m.completeness_median = NumpyMedian(comp);

  if (details != nullptr) {
    details->down_dist.assign(down.size(), -1.0);
    for (size_t k = 0; k < masked.in_obs_down_index.size(); ++k) details->down_dist[masked.in_obs_down_index[k]] = d2s[k];
    details->stl_dist.assign(gt.stl_points.size(), -1.0);
    for (size_t k = 0; k < stl_above_index.size(); ++k) details->stl_dist[stl_above_index[k]] = s2d[k];
    details->down_points = std::move(down);
  }
  return m;
}

}  // namespace igev::eval
