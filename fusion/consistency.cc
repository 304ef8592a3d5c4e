#include "fusion/consistency.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"

namespace igev::fusion {
namespace {

template <typename Derived>
auto RoundToFloat(const Eigen::MatrixBase<Derived>& m) {
  return m.template cast<float>().template cast<double>().eval();
}

}  // namespace

FusionCamera MakeFusionCamera(const io::MvsnetCamera& camera, int camera_width, int camera_height,
                              int depth_width, int depth_height) {
  THROW_CHECK(camera_width > 0 && camera_height > 0) << camera_width << "x" << camera_height;
  THROW_CHECK(depth_width > 0 && depth_height > 0) << depth_width << "x" << depth_height;
  FusionCamera cam;
  cam.width = depth_width;
  cam.height = depth_height;
  cam.cam_from_world = RoundToFloat(camera.extrinsic);
  Eigen::Matrix3f K = camera.intrinsic.cast<float>();
  // float32 array *= Python float: numpy computes in float32 with the scale rounded to float32.
  const float scale_x = static_cast<float>(static_cast<double>(depth_width) / camera_width);
  const float scale_y = static_cast<float>(static_cast<double>(depth_height) / camera_height);
  for (int c = 0; c < 3; ++c) {
    K(0, c) = K(0, c) * scale_x;
    K(1, c) = K(1, c) * scale_y;
  }
  cam.K = K.cast<double>();
  THROW_CHECK(std::abs(cam.K.determinant()) > 0) << "singular intrinsic matrix";
  cam.K_inv = RoundToFloat(cam.K.inverse());
  Eigen::FullPivLU<Eigen::Matrix4d> lu(cam.cam_from_world);
  THROW_CHECK(lu.isInvertible()) << "singular extrinsic matrix";
  cam.world_from_cam = RoundToFloat(lu.inverse());
  return cam;
}

namespace {

// np.matmul of two float32 4x4 arrays, computed as numpy does for them: each entry accumulated over k
// in order, in float32, with a rounding after every multiply and every add (no fused multiply-add;
// fusion.cmake builds this library with -ffp-contract=off). On the fixture this, and not a
// double-precision product rounded once, reproduces the authors' cloud bit for bit: the relative pose
// multiplies depths up to 1.7e11 (the floor towards the horizon), where one float32 ulp of a matrix
// entry changes the kept set.
Eigen::Matrix4d Float32Product(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  Eigen::Matrix4d c;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      float acc = 0.0f;
      for (int k = 0; k < 4; ++k) {
        volatile float product = static_cast<float>(a(i, k)) * static_cast<float>(b(k, j));
        acc = acc + product;
      }
      c(i, j) = acc;
    }
  }
  return c;
}

}  // namespace

PairTransform MakePairTransform(const FusionCamera& ref, const FusionCamera& src) {
  PairTransform pair;
  pair.src_from_ref = Float32Product(src.cam_from_world, ref.world_from_cam);
  pair.ref_from_src = Float32Product(ref.cam_from_world, src.world_from_cam);
  return pair;
}

void ComputePairGeometry(const cv::Mat& ref_depth, const FusionCamera& ref, const cv::Mat& src_depth,
                         const FusionCamera& src, const PairTransform& pair, int row_begin, int row_end,
                         PairGeometry* geometry) {
  THROW_CHECK(ref_depth.type() == CV_32FC1 && src_depth.type() == CV_32FC1);
  THROW_CHECK(0 <= row_begin && row_begin < row_end && row_end <= ref_depth.rows);
  const int width = ref_depth.cols;
  const int rows = row_end - row_begin;
  const size_t n = static_cast<size_t>(rows) * width;
  std::vector<double> xs(n), ys(n);
  cv::Mat map_x(rows, width, CV_32FC1), map_y(rows, width, CV_32FC1);
  const Eigen::Matrix3d& Ki_r = ref.K_inv;
  const Eigen::Matrix3d& K_s = src.K;
  const Eigen::Matrix4d& M = pair.src_from_ref;
  for (int r = 0; r < rows; ++r) {
    const int y = row_begin + r;
    const float* d_row = ref_depth.ptr<float>(y);
    float* mx = map_x.ptr<float>(r);
    float* my = map_y.ptr<float>(r);
    for (int x = 0; x < width; ++x) {
      const double d = d_row[x];
      const double p0 = x * d, p1 = y * d, p2 = d;
      const double a0 = Ki_r(0, 0) * p0 + Ki_r(0, 1) * p1 + Ki_r(0, 2) * p2;
      const double a1 = Ki_r(1, 0) * p0 + Ki_r(1, 1) * p1 + Ki_r(1, 2) * p2;
      const double a2 = Ki_r(2, 0) * p0 + Ki_r(2, 1) * p1 + Ki_r(2, 2) * p2;
      const double b0 = M(0, 0) * a0 + M(0, 1) * a1 + M(0, 2) * a2 + M(0, 3);
      const double b1 = M(1, 0) * a0 + M(1, 1) * a1 + M(1, 2) * a2 + M(1, 3);
      const double b2 = M(2, 0) * a0 + M(2, 1) * a1 + M(2, 2) * a2 + M(2, 3);
      const double k0 = K_s(0, 0) * b0 + K_s(0, 1) * b1 + K_s(0, 2) * b2;
      const double k1 = K_s(1, 0) * b0 + K_s(1, 1) * b1 + K_s(1, 2) * b2;
      const double k2 = K_s(2, 0) * b0 + K_s(2, 1) * b1 + K_s(2, 2) * b2;
      const size_t i = static_cast<size_t>(r) * width + x;
      xs[i] = k0 / k2;
      ys[i] = k1 / k2;
      mx[x] = static_cast<float>(xs[i]);
      my[x] = static_cast<float>(ys[i]);
    }
  }
  cv::Mat sampled;
  cv::remap(src_depth, sampled, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));

  geometry->dist.resize(n);
  geometry->rel.resize(n);
  geometry->depth_reproj.resize(n);
  const Eigen::Matrix3d& Ki_s = src.K_inv;
  const Eigen::Matrix3d& K_r = ref.K;
  const Eigen::Matrix4d& N = pair.ref_from_src;
  for (int r = 0; r < rows; ++r) {
    const int y = row_begin + r;
    const float* d_row = ref_depth.ptr<float>(y);
    const float* s_row = sampled.ptr<float>(r);
    for (int x = 0; x < width; ++x) {
      const size_t i = static_cast<size_t>(r) * width + x;
      const double s = s_row[x];
      const double q0 = xs[i] * s, q1 = ys[i] * s, q2 = s;
      const double a0 = Ki_s(0, 0) * q0 + Ki_s(0, 1) * q1 + Ki_s(0, 2) * q2;
      const double a1 = Ki_s(1, 0) * q0 + Ki_s(1, 1) * q1 + Ki_s(1, 2) * q2;
      const double a2 = Ki_s(2, 0) * q0 + Ki_s(2, 1) * q1 + Ki_s(2, 2) * q2;
      const double b0 = N(0, 0) * a0 + N(0, 1) * a1 + N(0, 2) * a2 + N(0, 3);
      const double b1 = N(1, 0) * a0 + N(1, 1) * a1 + N(1, 2) * a2 + N(1, 3);
      const double b2 = N(2, 0) * a0 + N(2, 1) * a1 + N(2, 2) * a2 + N(2, 3);
      const double k0 = K_r(0, 0) * b0 + K_r(0, 1) * b1 + K_r(0, 2) * b2;
      const double k1 = K_r(1, 0) * b0 + K_r(1, 1) * b1 + K_r(1, 2) * b2;
      const double k2 = K_r(2, 0) * b0 + K_r(2, 1) * b1 + K_r(2, 2) * b2;
      const float depth_reproj = static_cast<float>(b2);
      const float x_reproj = static_cast<float>(k0 / (k2 + 1e-6));
      const float y_reproj = static_cast<float>(k1 / (k2 + 1e-6));
      const double dx = static_cast<double>(x_reproj) - x;
      const double dy = static_cast<double>(y_reproj) - y;
      geometry->dist[i] = std::sqrt(dx * dx + dy * dy);
      const float d_ref = d_row[x];
      geometry->rel[i] = std::fabs(depth_reproj - d_ref) / d_ref;
      geometry->depth_reproj[i] = depth_reproj;
    }
  }
}

DynamicThresholds MakeDynamicThresholds(double log_scale) {
  DynamicThresholds t;
  // Python: `10 ** thre * 4` and `10 ** thre * 1300`, then `i / thre1`.
  const double p = std::pow(10.0, log_scale);
  const double thre1 = p * 4;
  const double thre2 = p * 1300;
  for (int i = kDynamicMinLevel; i <= kDynamicMaxLevel; ++i) {
    t.pixel[i] = i / thre1;
    t.depth[i] = static_cast<float>(i / thre2);
  }
  return t;
}

bool DynamicKeep(const int* min_level_per_source, int num_sources) {
  int count_at_level[kDynamicMaxLevel + 2] = {};
  for (int s = 0; s < num_sources; ++s) {
    const int level = min_level_per_source[s];
    THROW_CHECK(level >= kDynamicMinLevel && level <= kDynamicMaxLevel + 1) << level;
    if (level <= kDynamicMaxLevel) ++count_at_level[level];
  }
  // count_i = number of sources passing level i = those whose smallest passing level is <= i.
  int count = 0;
  const int top = std::min(num_sources, kDynamicMaxLevel);
  for (int i = kDynamicMinLevel; i <= top; ++i) {
    count += count_at_level[i];
    if (count >= i) return true;
  }
  return false;
}

DynamicGrid::DynamicGrid(double lo, double hi, int rounds) : steps_(1 << rounds), lo_(lo), hi_(hi) {
  THROW_CHECK(rounds >= 1 && rounds <= 16) << rounds;
  THROW_CHECK_LT(lo, hi);
  values_.assign(steps_, 0.0);
  Fill(lo, hi, 0, steps_);
  thresholds_.resize(steps_);
  for (int k = 1; k < steps_; ++k) {
    thresholds_[k] = MakeDynamicThresholds(values_[k]);
    if (k == 1) continue;
    // The exactness of the one-pass search rests on this monotonicity.
    THROW_CHECK_GT(values_[k], values_[k - 1]);
    for (int i = kDynamicMinLevel; i <= kDynamicMaxLevel; ++i) {
      THROW_CHECK(thresholds_[k].pixel[i] <= thresholds_[k - 1].pixel[i] &&
                  thresholds_[k].depth[i] <= thresholds_[k - 1].depth[i]);
    }
  }
}

void DynamicGrid::Fill(double l, double r, int kl, int kr) {
  if (kr - kl < 2) return;
  const int k = (kl + kr) / 2;
  const double t = (l + r) / 2;  // as filter_depth: thre = (thre_left + thre_right) / 2
  values_[k] = t;
  Fill(l, t, kl, k);
  Fill(t, r, k, kr);
}

bool DynamicGrid::KeptAt(int k, const double* dist, const float* rel, int num_sources) const {
  const DynamicThresholds& t = thresholds_[k];
  int min_level[kDynamicMaxSources];
  for (int s = 0; s < num_sources; ++s) {
    int level = kDynamicMinLevel;
    while (level <= kDynamicMaxLevel && !t.Pass(level, dist[s], rel[s])) ++level;
    min_level[s] = level;
  }
  return DynamicKeep(min_level, num_sources);
}

int DynamicGrid::CriticalIndex(const double* dist, const float* rel, int num_sources) const {
  if (num_sources < kDynamicMinLevel) return 0;
  // m_s = max(4 dist, 1300 rel): source s passes level i at t about when m_s * 10^t < i. With the m
  // sorted ascending, the pixel is kept when m_(i) * 10^t < i for some i, i.e. for t below
  // max_i log10(i / m_(i)).
  const DynamicThresholds& loosest = thresholds_[1];
  double m[kDynamicMaxSources];
  int count = 0;
  for (int s = 0; s < num_sources; ++s) {
    if (dist[s] < loosest.pixel[kDynamicMaxLevel] && rel[s] < loosest.depth[kDynamicMaxLevel]) {
      m[count++] = std::max(4.0 * dist[s], 1300.0 * static_cast<double>(rel[s]));
    }
  }
  if (count < kDynamicMinLevel) return 0;  // fewer than 2 sources can ever pass
  for (int a = 1; a < count; ++a) {  // insertion sort: at most 10 values
    const double v = m[a];
    int b = a;
    for (; b > 0 && m[b - 1] > v; --b) m[b] = m[b - 1];
    m[b] = v;
  }
  const int top = std::min(count, kDynamicMaxLevel);
  double t_star = -std::numeric_limits<double>::infinity();
  for (int i = kDynamicMinLevel; i <= top; ++i) t_star = std::max(t_star, std::log10(i / m[i - 1]));
  const double guess = (t_star - lo_) * steps_ / (hi_ - lo_);
  int k = 1;
  if (guess >= steps_ - 1) {
    k = steps_ - 1;
  } else if (guess > 1) {
    k = static_cast<int>(guess);
  }
  // Settle with the exact (monotone) test.
  while (k > 0 && !KeptAt(k, dist, rel, num_sources)) --k;
  while (k + 1 < steps_ && KeptAt(k + 1, dist, rel, num_sources)) ++k;
  return k;
}

double NumpyPairwiseSum(const double* a, size_t n) {
  constexpr size_t kBlock = 128;  // PW_BLOCKSIZE in numpy/core/src/umath/loops_utils.h.src
  if (n < 8) {
    double res = 0.;
    for (size_t i = 0; i < n; ++i) res += a[i];
    return res;
  }
  if (n <= kBlock) {
    double r[8];
    for (int j = 0; j < 8; ++j) r[j] = a[j];
    size_t i = 8;
    for (; i < n - (n % 8); i += 8) {
      for (int j = 0; j < 8; ++j) r[j] += a[i + j];
    }
    double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i];
    return res;
  }
  size_t n2 = n / 2;
  n2 -= n2 % 8;
  return NumpyPairwiseSum(a, n2) + NumpyPairwiseSum(a + n2, n - n2);
}

}  // namespace igev::fusion
