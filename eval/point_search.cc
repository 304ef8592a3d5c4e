#include "eval/point_search.h"

#include <nanoflann.hpp>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <new>
#include <thread>

#include "io/base/check.h"
#include "io/base/parallel.h"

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

// A large, uninitialised array of trivially copyable values in anonymous memory backed by
// transparent huge pages where the kernel allows it. The thinning touches several hundred MB of
// fresh buffers for a DTU-size cloud; with 4 KiB pages the page faults (and std::vector's zeroing)
// cost more than the algorithm itself on a virtual machine.
template <typename T>
class LargeArray {
 public:
  explicit LargeArray(size_t n) : size_(n) {
    bytes_ = std::max<size_t>(1, (n * sizeof(T) + kHugePage - 1) / kHugePage) * kHugePage;
    void* p = mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    madvise(p, bytes_, MADV_HUGEPAGE);  // advisory: ignored where THP is off
    data_ = static_cast<T*>(p);
  }
  ~LargeArray() { munmap(data_, bytes_); }
  LargeArray(const LargeArray&) = delete;
  LargeArray& operator=(const LargeArray&) = delete;
  T& operator[](size_t i) { return data_[i]; }
  const T& operator[](size_t i) const { return data_[i]; }
  T* data() { return data_; }
  size_t size() const { return size_; }

 private:
  static constexpr size_t kHugePage = size_t{2} << 20;
  T* data_ = nullptr;
  size_t size_ = 0;
  size_t bytes_ = 0;
};

// Sorts `items` in parallel: each thread sorts one slice, then slices are merged pairwise between
// `items` and `scratch` (same size). Returns the buffer holding the result.
KeyIndex* ParallelSort(KeyIndex* items, KeyIndex* scratch, size_t n, int num_threads) {
  const size_t parts = static_cast<size_t>(std::max(1, num_threads));
  if (parts == 1 || n < (1u << 16)) {
    std::sort(items, items + n);
    return items;
  }
  std::vector<size_t> bounds(parts + 1);
  for (size_t p = 0; p <= parts; ++p) bounds[p] = n * p / parts;
  ParallelForChunks(parts, num_threads, 1, [&](size_t b, size_t e) {
    for (size_t p = b; p < e; ++p) std::sort(items + bounds[p], items + bounds[p + 1]);
  });
  KeyIndex* src = items;
  KeyIndex* dst = scratch;
  while (bounds.size() > 2) {
    std::vector<size_t> merged;
    for (size_t p = 0; p + 1 < bounds.size(); p += 2) merged.push_back(bounds[p]);
    merged.push_back(n);
    const size_t num_slices = bounds.size() - 1;
    ParallelForChunks((num_slices + 1) / 2, num_threads, 1, [&](size_t b, size_t e) {
      for (size_t m = b; m < e; ++m) {
        const size_t lo = bounds[2 * m];
        const size_t mid = bounds[std::min(2 * m + 1, num_slices)];
        const size_t hi = bounds[std::min(2 * m + 2, num_slices)];
        std::merge(src + lo, src + mid, src + mid, src + hi, dst + lo);
      }
    });
    bounds = merged;
    std::swap(src, dst);
  }
  return src;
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

namespace {

// Step 1 of the thinning: one 64-bit cell key per point (x, y, z cells, z fastest) with its index.
void FillCellKeys(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& origin,
                  const Eigen::Vector3d& extent, double cell_size, int num_threads, LargeArray<KeyIndex>* items) {
  const size_t n = points.size();
  const Eigen::Vector3d max_cell = ((extent - origin) / cell_size).array().floor();
  if ((max_cell.array() + 1 <= kMaxCell).all()) {
    ParallelForChunks(n, num_threads, 1 << 16, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) {
        uint64_t key = 0;
        for (int c = 0; c < 3; ++c) {
          const uint64_t cell = static_cast<uint64_t>(std::floor((points[i][c] - origin[c]) / cell_size)) + 1;
          key = (key << kBitsPerAxis) | cell;
        }
        (*items)[i] = {key, static_cast<uint32_t>(i)};
      }
    });
    return;
  }
  std::vector<uint32_t> cx = AxisCells(points, 0, origin[0], cell_size);
  std::vector<uint32_t> cy = AxisCells(points, 1, origin[1], cell_size);
  std::vector<uint32_t> cz = AxisCells(points, 2, origin[2], cell_size);
  for (size_t i = 0; i < n; ++i) {
    (*items)[i].key = (uint64_t{cx[i]} << (2 * kBitsPerAxis)) | (uint64_t{cy[i]} << kBitsPerAxis) | cz[i];
    (*items)[i].index = static_cast<uint32_t>(i);
  }
}

size_t CountCells(const KeyIndex* sorted, size_t n) {
  size_t num_cells = 0;
  for (size_t p = 0; p < n; ++p) num_cells += (p == 0 || sorted[p].key != sorted[p - 1].key);
  return num_cells;
}

// Step 2: the cells (unique keys of the sorted points) and the points in cell order: position,
// cell and original index.
struct SortedCells {
  struct Xyz {
    double v[3];
  };

  SortedCells(const KeyIndex* sorted, const std::vector<Eigen::Vector3d>& points, int num_threads)
      : n(points.size()),
        num_cells(CountCells(sorted, n)),
        cell_keys(num_cells),
        cell_begin(num_cells + 1),
        sorted_cell(n),
        sorted_points(n),
        sorted_index(n),
        position(n) {
    for (size_t p = 0, c = 0; p < n; ++p) {
      if (p == 0 || sorted[p].key != sorted[p - 1].key) {
        cell_keys[c] = sorted[p].key;
        cell_begin[c] = static_cast<uint32_t>(p);
        ++c;
      }
      sorted_cell[p] = static_cast<uint32_t>(c - 1);
    }
    cell_begin[num_cells] = static_cast<uint32_t>(n);
    ParallelForChunks(n, num_threads, 1 << 16, [&](size_t b, size_t e) {
      for (size_t p = b; p < e; ++p) {
        sorted_index[p] = sorted[p].index;
        position[sorted[p].index] = static_cast<uint32_t>(p);
        const Eigen::Vector3d& x = points[sorted[p].index];
        sorted_points[p] = {{x[0], x[1], x[2]}};
      }
    });
  }

  size_t n, num_cells;
  LargeArray<uint64_t> cell_keys;
  LargeArray<uint32_t> cell_begin;   // first sorted position of each cell, and n
  LargeArray<uint32_t> sorted_cell;  // the cell of each sorted position
  LargeArray<Xyz> sorted_points;
  LargeArray<uint32_t> sorted_index;  // sorted position -> original index
  LargeArray<uint32_t> position;      // original index -> sorted position
};

// Step 3: for each cell and each of the 9 (dx, dy) neighbour columns, the range of sorted positions
// of the cells (cx+dx, cy+dy, cz-1..cz+1): contiguous because keys order z fastest. One monotone
// sweep per column offset; 18 entries per cell.
void NeighbourRanges(const SortedCells& cells, int num_threads, LargeArray<uint32_t>* ranges) {
  const size_t num_cells = cells.num_cells;
  ParallelForChunks(9, num_threads, 1, [&](size_t b, size_t e) {
    for (size_t d = b; d < e; ++d) {
      const int64_t dx = static_cast<int64_t>(d / 3) - 1;
      const int64_t dy = static_cast<int64_t>(d % 3) - 1;
      const int64_t offset = dx * (int64_t{1} << (2 * kBitsPerAxis)) + dy * (int64_t{1} << kBitsPerAxis);
      size_t lo_cell = 0;
      for (size_t c = 0; c < num_cells; ++c) {
        const uint64_t lo = static_cast<uint64_t>(static_cast<int64_t>(cells.cell_keys[c]) + offset - 1);
        const uint64_t hi = lo + 2;
        while (lo_cell < num_cells && cells.cell_keys[lo_cell] < lo) ++lo_cell;
        size_t hi_cell = lo_cell;
        while (hi_cell < num_cells && cells.cell_keys[hi_cell] <= hi) ++hi_cell;
        (*ranges)[c * 18 + 2 * d] = cells.cell_begin[lo_cell];
        (*ranges)[c * 18 + 2 * d + 1] = cells.cell_begin[hi_cell];
      }
    }
  });
}

// Step 4: the greedy pass itself, sequential by definition (each decision depends on earlier ones).
// Returns the kept original indices in increasing order.
std::vector<uint32_t> GreedyPass(const SortedCells& cells, const LargeArray<uint32_t>& ranges, double r2) {
  const size_t n = cells.n;
  // `removed` is indexed by sorted position (fresh anonymous memory reads as zero).
  LargeArray<uint8_t> removed(n);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t p = cells.position[i];
    if (removed[p]) continue;
    const double* x = cells.sorted_points[p].v;
    const uint32_t* cell_ranges = &ranges[size_t{cells.sorted_cell[p]} * 18];
    for (int d = 0; d < 9; ++d) {
      const uint32_t end = cell_ranges[2 * d + 1];
      for (uint32_t q = cell_ranges[2 * d]; q < end; ++q) {
        if (removed[q] || cells.sorted_index[q] <= i) continue;
        const double* y = cells.sorted_points[q].v;
        const double ex = x[0] - y[0];
        double d2 = ex * ex;
        const double ey = x[1] - y[1];
        d2 += ey * ey;
        const double ez = x[2] - y[2];
        d2 += ez * ez;
        if (d2 <= r2) removed[q] = 1;
      }
    }
  }
  std::vector<uint32_t> kept;
  for (size_t i = 0; i < n; ++i) {
    if (!removed[cells.position[i]]) kept.push_back(static_cast<uint32_t>(i));
  }
  return kept;
}

}  // namespace

std::vector<uint32_t> GreedyRadiusThinning(const std::vector<Eigen::Vector3d>& points, double radius,
                                           int num_threads) {
  THROW_CHECK(std::isfinite(radius) && radius > 0) << "radius " << radius;
  const size_t n = points.size();
  THROW_CHECK_LT(n, size_t{std::numeric_limits<uint32_t>::max()}) << "too many points";
  if (n == 0) return {};
  Eigen::Vector3d origin = points[0];
  Eigen::Vector3d extent = points[0];
  for (const Eigen::Vector3d& p : points) {
    THROW_CHECK(p.allFinite()) << "non-finite point in the radius thinning";
    origin = origin.cwiseMin(p);
    extent = extent.cwiseMax(p);
  }
  // Slightly larger than the radius so that rounding in the cell computation can never put two
  // points within the radius more than one cell apart.
  const double cell_size = radius * (1 + 1e-6);
  LargeArray<KeyIndex> items(n);
  FillCellKeys(points, origin, extent, cell_size, num_threads, &items);
  LargeArray<KeyIndex> scratch(num_threads > 1 ? n : 0);
  const KeyIndex* sorted = ParallelSort(items.data(), scratch.data(), n, num_threads);
  const SortedCells cells(sorted, points, num_threads);
  LargeArray<uint32_t> ranges(cells.num_cells * 18);
  NeighbourRanges(cells, num_threads, &ranges);
  return GreedyPass(cells, ranges, radius * radius);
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

void CheckEvaluatedCloud(const std::vector<Eigen::Vector3d>& points, const std::string& source, const std::string& what) {
  if (points.empty()) THROW_DATA_ERROR(source) << "the " << what << " has no points";
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      THROW_DATA_ERROR(source) << "non-finite " << what << " point " << i << ": " << points[i].transpose();
    }
  }
}

std::vector<Eigen::Vector3d> ToDoublePoints(const std::vector<Eigen::Vector3f>& points) {
  std::vector<Eigen::Vector3d> out(points.size());
  for (size_t i = 0; i < points.size(); ++i) out[i] = points[i].cast<double>();
  return out;
}

double NumpyMean(const std::vector<double>& values) {
  long double sum = 0;
  for (double v : values) sum += v;
  return static_cast<double>(sum / static_cast<long double>(values.size()));
}

double NumpyMedian(std::vector<double> values) {
  const size_t n = values.size();
  const size_t mid = n / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  const double upper = values[mid];
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + mid);
  return (lower + upper) / 2;
}

}  // namespace igev::eval
