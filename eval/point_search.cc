#include "eval/point_search.h"

#include <nanoflann.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>

#include "io/base/check.h"

namespace igev::eval {
namespace {

// Grid cell coordinates are packed 21 bits per axis into one 64-bit key. Cells are offset to start at
// 1 so that the neighbours c-1 and c+1 of every occupied cell stay inside [0, 2^21).
constexpr int kBitsPerAxis = 21;
constexpr uint32_t kMaxCell = (1u << kBitsPerAxis) - 2;

struct KeyIndex {
  uint64_t key;
  uint32_t index;
  bool operator<(const KeyIndex& other) const {
    return key < other.key || (key == other.key && index < other.index);
  }
};

// Per-point cell coordinate along one axis, in [1, kMaxCell]. When the raw extent in cells is too
// large for 21 bits (far outliers), the occupied cell values are compressed while keeping adjacency:
// consecutive occupied values that differ by one stay one apart, larger gaps become two. Adjacency
// may only be over-estimated (huge doubles), which costs distance tests but never misses a neighbour.
std::vector<uint32_t> AxisCells(const std::vector<Eigen::Vector3d>& points, int axis, double origin,
                                double cell_size) {
  const size_t n = points.size();
  std::vector<double> raw(n);
  double max_raw = 0;
  for (size_t i = 0; i < n; ++i) {
    raw[i] = std::floor((points[i][axis] - origin) / cell_size);
    max_raw = std::max(max_raw, raw[i]);
  }
  std::vector<uint32_t> cells(n);
  if (max_raw + 1 <= kMaxCell) {
    for (size_t i = 0; i < n; ++i) cells[i] = static_cast<uint32_t>(raw[i]) + 1;
    return cells;
  }
  std::vector<double> values = raw;
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  std::vector<uint32_t> compressed(values.size());
  uint64_t next = 1;
  for (size_t k = 0; k < values.size(); ++k) {
    if (k > 0) next += (values[k] <= values[k - 1] + 1) ? 1 : 2;
    THROW_CHECK_LE(next, kMaxCell) << "the point cloud occupies too many distinct grid cells along "
                                   << "axis " << axis << " for the radius thinning";
    compressed[k] = static_cast<uint32_t>(next);
  }
  for (size_t i = 0; i < n; ++i) {
    const size_t k = std::lower_bound(values.begin(), values.end(), raw[i]) - values.begin();
    cells[i] = compressed[k];
  }
  return cells;
}

// Sorts in parallel: each thread sorts one slice, then slices are merged pairwise.
void ParallelSort(std::vector<KeyIndex>* items, int num_threads) {
  const size_t n = items->size();
  const size_t parts = static_cast<size_t>(std::max(1, num_threads));
  if (parts == 1 || n < (1u << 16)) {
    std::sort(items->begin(), items->end());
    return;
  }
  std::vector<size_t> bounds(parts + 1);
  for (size_t p = 0; p <= parts; ++p) bounds[p] = n * p / parts;
  ParallelForChunks(parts, num_threads, 1, [&](size_t b, size_t e) {
    for (size_t p = b; p < e; ++p) std::sort(items->begin() + bounds[p], items->begin() + bounds[p + 1]);
  });
  for (size_t width = 1; width < parts; width *= 2) {
    std::vector<size_t> starts;
    for (size_t p = 0; p + width < parts; p += 2 * width) starts.push_back(p);
    ParallelForChunks(starts.size(), num_threads, 1, [&](size_t b, size_t e) {
      for (size_t s = b; s < e; ++s) {
        const size_t p = starts[s];
        std::inplace_merge(items->begin() + bounds[p], items->begin() + bounds[p + width],
                           items->begin() + bounds[std::min(parts, p + 2 * width)]);
      }
    });
  }
}

struct PointsAdaptor {
  const std::vector<Eigen::Vector3d>* points;
  size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(uint32_t index, size_t dim) const { return (*points)[index][dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bb*/) const {
    return false;
  }
};

// The 1-NN result set nanoflann's search expects (addPoint / worstDist / full); simpler than
// KNNResultSet(1) and free of its insertion loop.
class NearestResultSet {
 public:
  using DistanceType = double;
  using IndexType = uint32_t;
  bool full() const { return true; }
  double worstDist() const { return best_d2_; }
  bool addPoint(double d2, uint32_t index) {
    if (d2 < best_d2_) {
      best_d2_ = d2;
      best_index_ = index;
    }
    return true;
  }
  double best_d2() const { return best_d2_; }
  uint32_t best_index() const { return best_index_; }

 private:
  double best_d2_ = std::numeric_limits<double>::infinity();
  uint32_t best_index_ = 0;
};

// Squared distances accumulate x, y, z in order in double, exactly as sklearn's Euclidean rdist.
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<double, PointsAdaptor, double, uint32_t>, PointsAdaptor, 3, uint32_t>;

}  // namespace

void ParallelForChunks(size_t n, int num_threads, size_t chunk,
                       const std::function<void(size_t begin, size_t end)>& fn) {
  if (n == 0) return;
  chunk = std::max<size_t>(1, chunk);
  const size_t num_chunks = (n + chunk - 1) / chunk;
  const size_t threads = std::min<size_t>(std::max(1, num_threads), num_chunks);
  if (threads == 1) {
    fn(0, n);
    return;
  }
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    try {
      while (true) {
        const size_t c = next.fetch_add(1);
        if (c >= num_chunks) break;
        fn(c * chunk, std::min(n, (c + 1) * chunk));
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = num_chunks;  // stop handing out work
    }
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

std::vector<uint32_t> GreedyRadiusThinning(const std::vector<Eigen::Vector3d>& points, double radius,
                                           int num_threads) {
  THROW_CHECK(std::isfinite(radius) && radius > 0) << "radius " << radius;
  const size_t n = points.size();
  THROW_CHECK_LT(n, size_t{std::numeric_limits<uint32_t>::max()}) << "too many points";
  if (n == 0) return {};
  Eigen::Vector3d origin = points[0];
  for (const Eigen::Vector3d& p : points) {
    THROW_CHECK(p.allFinite()) << "non-finite point in the radius thinning";
    origin = origin.cwiseMin(p);
  }
  // Slightly larger than the radius so that rounding in the cell computation can never put two
  // points within the radius more than one cell apart.
  const double cell_size = radius * (1 + 1e-6);
  const double r2 = radius * radius;

  std::vector<KeyIndex> items(n);
  {
    std::vector<uint32_t> cx = AxisCells(points, 0, origin[0], cell_size);
    std::vector<uint32_t> cy = AxisCells(points, 1, origin[1], cell_size);
    std::vector<uint32_t> cz = AxisCells(points, 2, origin[2], cell_size);
    for (size_t i = 0; i < n; ++i) {
      items[i].key = (uint64_t{cx[i]} << (2 * kBitsPerAxis)) | (uint64_t{cy[i]} << kBitsPerAxis) | cz[i];
      items[i].index = static_cast<uint32_t>(i);
    }
  }
  ParallelSort(&items, num_threads);

  // Points in cell order, with their position, cell and original index.
  std::vector<Eigen::Vector3d> sorted_points(n);
  std::vector<uint32_t> sorted_index(n), position(n), sorted_cell(n);
  std::vector<uint64_t> cell_keys;
  std::vector<uint32_t> cell_begin;
  for (size_t p = 0; p < n; ++p) {
    if (p == 0 || items[p].key != items[p - 1].key) {
      cell_keys.push_back(items[p].key);
      cell_begin.push_back(static_cast<uint32_t>(p));
    }
    sorted_cell[p] = static_cast<uint32_t>(cell_keys.size() - 1);
  }
  const size_t num_cells = cell_keys.size();
  cell_begin.push_back(static_cast<uint32_t>(n));
  ParallelForChunks(n, num_threads, 1 << 16, [&](size_t b, size_t e) {
    for (size_t p = b; p < e; ++p) {
      sorted_index[p] = items[p].index;
      position[items[p].index] = static_cast<uint32_t>(p);
      sorted_points[p] = points[items[p].index];
    }
  });
  std::vector<KeyIndex>().swap(items);

  // For each cell and each of the 9 (dx, dy) neighbour columns, the range of sorted positions of the
  // cells (cx+dx, cy+dy, cz-1..cz+1): contiguous because keys order z fastest. One monotone sweep per
  // column offset.
  std::vector<uint32_t> ranges(num_cells * 18);
  ParallelForChunks(9, num_threads, 1, [&](size_t b, size_t e) {
    for (size_t d = b; d < e; ++d) {
      const int64_t dx = static_cast<int64_t>(d / 3) - 1;
      const int64_t dy = static_cast<int64_t>(d % 3) - 1;
      const int64_t offset = dx * (int64_t{1} << (2 * kBitsPerAxis)) + dy * (int64_t{1} << kBitsPerAxis);
      size_t lo_cell = 0;
      for (size_t c = 0; c < num_cells; ++c) {
        const uint64_t lo = static_cast<uint64_t>(static_cast<int64_t>(cell_keys[c]) + offset - 1);
        const uint64_t hi = lo + 2;
        while (lo_cell < num_cells && cell_keys[lo_cell] < lo) ++lo_cell;
        size_t hi_cell = lo_cell;
        while (hi_cell < num_cells && cell_keys[hi_cell] <= hi) ++hi_cell;
        ranges[c * 18 + 2 * d] = cell_begin[lo_cell];
        ranges[c * 18 + 2 * d + 1] = cell_begin[hi_cell];
      }
    }
  });

  // The greedy pass itself is sequential by definition (each decision depends on earlier ones).
  std::vector<uint8_t> alive(n, 1);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t p = position[i];
    if (!alive[p]) continue;
    const Eigen::Vector3d& x = sorted_points[p];
    const uint32_t* cell_ranges = &ranges[size_t{sorted_cell[p]} * 18];
    for (int d = 0; d < 9; ++d) {
      const uint32_t end = cell_ranges[2 * d + 1];
      for (uint32_t q = cell_ranges[2 * d]; q < end; ++q) {
        if (!alive[q] || sorted_index[q] <= i) continue;
        const double ex = x[0] - sorted_points[q][0];
        double d2 = ex * ex;
        const double ey = x[1] - sorted_points[q][1];
        d2 += ey * ey;
        const double ez = x[2] - sorted_points[q][2];
        d2 += ez * ez;
        if (d2 <= r2) alive[q] = 0;
      }
    }
  }
  std::vector<uint32_t> kept;
  for (size_t i = 0; i < n; ++i) {
    if (alive[position[i]]) kept.push_back(static_cast<uint32_t>(i));
  }
  return kept;
}

struct NearestNeighborIndex::Impl {
  PointsAdaptor adaptor;
  std::unique_ptr<KdTree> tree;
};

NearestNeighborIndex::NearestNeighborIndex(const std::vector<Eigen::Vector3d>& reference)
    : impl_(std::make_unique<Impl>()) {
  THROW_CHECK_LT(reference.size(), size_t{std::numeric_limits<uint32_t>::max()});
  impl_->adaptor.points = &reference;
  // Leaves of ~16 points: a good balance between tree depth and leaf scans for 1-NN queries.
  impl_->tree = std::make_unique<KdTree>(3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
}

NearestNeighborIndex::~NearestNeighborIndex() = default;

size_t NearestNeighborIndex::size() const { return impl_->adaptor.points->size(); }

double NearestNeighborIndex::Nearest(const Eigen::Vector3d& query, uint32_t* index) const {
  THROW_CHECK_GT(size(), 0u) << "nearest-neighbour query on an empty reference set";
  NearestResultSet result;
  impl_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (index != nullptr) *index = result.best_index();
  return std::sqrt(result.best_d2());
}

std::vector<double> NearestNeighborIndex::Distances(const std::vector<Eigen::Vector3d>& queries,
                                                    int num_threads) const {
  THROW_CHECK_GT(size(), 0u) << "nearest-neighbour query on an empty reference set";
  std::vector<double> distances(queries.size());
  ParallelForChunks(queries.size(), num_threads, 1 << 14, [&](size_t b, size_t e) {
    nanoflann::SearchParams params;
    for (size_t q = b; q < e; ++q) {
      NearestResultSet result;
      impl_->tree->findNeighbors(result, queries[q].data(), params);
      distances[q] = std::sqrt(result.best_d2());
    }
  });
  return distances;
}

}  // namespace igev::eval
