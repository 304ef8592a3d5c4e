// Spatial search for the DTU evaluation: greedy radius thinning on a uniform grid and exact
// nearest-neighbour distances with a nanoflann KD-tree, both parallel where the algorithm allows.
// nanoflann stays in point_search.cc.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace igev::eval {

// Greedy radius thinning as DTU's reducePts_haa.m and DTUeval-python do it: the points are visited in
// index order; each point that is still alive keeps itself and removes every later point within
// `radius` (squared Euclidean distance <= radius^2, as sklearn's radius_neighbors). Returns the
// indices of the kept points in increasing order. Exact: neighbours are found on a grid of cells of
// side ~radius (27 cells per point). Throws igev::Error for a radius that is not positive and finite,
// or for non-finite points.
std::vector<uint32_t> GreedyRadiusThinning(const std::vector<Eigen::Vector3d>& points, double radius,
                                           int num_threads = 2);

// Exact nearest-neighbour search over a fixed reference set (a KD-tree built once). The reference
// points must outlive the index.
class NearestNeighborIndex {
 public:
  explicit NearestNeighborIndex(const std::vector<Eigen::Vector3d>& reference);
  ~NearestNeighborIndex();
  NearestNeighborIndex(const NearestNeighborIndex&) = delete;
  NearestNeighborIndex& operator=(const NearestNeighborIndex&) = delete;

  size_t size() const;
  // Euclidean distance from each query to its nearest reference point, computed on `num_threads`
  // threads. Requires a non-empty reference set.
  std::vector<double> Distances(const std::vector<Eigen::Vector3d>& queries, int num_threads = 2) const;
  // Distance and index of the nearest reference point of one query.
  double Nearest(const Eigen::Vector3d& query, uint32_t* index = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Throws DataError naming `source` if `points` is empty ("the <what> has no points") or holds a
// non-finite point ("non-finite <what> point <i>: x y z").
void CheckEvaluatedCloud(const std::vector<Eigen::Vector3d>& points, const std::string& source, const std::string& what);

// Small helpers of the evaluations (non-empty inputs):
std::vector<Eigen::Vector3d> ToDoublePoints(const std::vector<Eigen::Vector3f>& points);
// numpy's mean sums pairwise; a long double accumulator agrees to ~1e-16 relative.
double NumpyMean(const std::vector<double>& values);
// np.median: the middle value, or the mean of the two middle values.
double NumpyMedian(std::vector<double> values);

}  // namespace igev::eval
