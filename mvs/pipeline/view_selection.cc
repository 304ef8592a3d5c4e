#include "mvs/pipeline/view_selection.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "io/base/check.h"

namespace igev::mvs {

bool ViewSelectionOptions::Check() const {
  return theta0_deg >= 0 && sigma1 > 0 && sigma2 > 0 && max_sources >= 1 && std::isfinite(min_score);
}

bool DepthRangeOptions::Check() const {
  return low_percentile >= 0 && high_percentile <= 100 && low_percentile < high_percentile && near_margin >= 0 &&
         near_margin < 1 && far_margin >= 0 && min_points >= 1;
}

std::vector<io::ViewPair> SelectSourceViews(const io::SparseModel& model, const std::vector<io::image_t>& image_ids,
                                            const ViewSelectionOptions& options) {
  THROW_CHECK(options.Check()) << "invalid view-selection options";
  const int n = static_cast<int>(image_ids.size());
  std::unordered_map<io::image_t, int> index_of;
  std::vector<Eigen::Vector3d> centers(n);
  for (int i = 0; i < n; ++i) {
    const auto it = model.images.find(image_ids[i]);
    THROW_CHECK(it != model.images.end()) << "image id " << image_ids[i] << " is not in the model";
    index_of[image_ids[i]] = i;
    centers[i] = it->second.ProjectionCenter();
  }

  std::vector<double> score(static_cast<size_t>(n) * n, 0.0);
  const double rad_to_deg = 180.0 / M_PI;
  std::vector<int> seen;
  for (const auto& [point_id, point] : model.points3D) {
    seen.clear();
    for (const io::TrackElement& el : point.track) {
      const auto it = index_of.find(el.image_id);
      if (it != index_of.end() && std::find(seen.begin(), seen.end(), it->second) == seen.end()) {
        seen.push_back(it->second);
      }
    }
    for (size_t a = 0; a < seen.size(); ++a) {
      for (size_t b = a + 1; b < seen.size(); ++b) {
        const Eigen::Vector3d ra = centers[seen[a]] - point.xyz;
        const Eigen::Vector3d rb = centers[seen[b]] - point.xyz;
        const double denom = ra.norm() * rb.norm();
        if (denom <= 0) continue;
        const double cosine = std::clamp(ra.dot(rb) / denom, -1.0, 1.0);
        const double theta = std::acos(cosine) * rad_to_deg;
        const double sigma = theta <= options.theta0_deg ? options.sigma1 : options.sigma2;
        const double d = theta - options.theta0_deg;
        const double s = std::exp(-d * d / (2 * sigma * sigma));
        score[seen[a] * n + seen[b]] += s;
        score[seen[b] * n + seen[a]] += s;
      }
    }
  }

  std::vector<io::ViewPair> pairs(n);
  for (int i = 0; i < n; ++i) {
    pairs[i].ref_id = i;
    for (int j = 0; j < n; ++j) {
      if (j != i && score[i * n + j] > options.min_score) pairs[i].sources.emplace_back(j, score[i * n + j]);
    }
    // Stable order: higher score first, then lower index.
    std::sort(pairs[i].sources.begin(), pairs[i].sources.end(), [](const auto& x, const auto& y) {
      return x.second != y.second ? x.second > y.second : x.first < y.first;
    });
    if (static_cast<int>(pairs[i].sources.size()) > options.max_sources) pairs[i].sources.resize(options.max_sources);
  }
  return pairs;
}

std::optional<std::pair<double, double>> ComputeDepthRange(const io::SparseModel& model, io::image_t image_id,
                                                           const DepthRangeOptions& options) {
  THROW_CHECK(options.Check()) << "invalid depth-range options";
  const auto it = model.images.find(image_id);
  THROW_CHECK(it != model.images.end()) << "image id " << image_id << " is not in the model";
  const io::Image& image = it->second;
  const Eigen::Matrix3d R = image.R();
  std::vector<double> depths;
  depths.reserve(image.points2D.size());
  for (const io::Point2D& p2 : image.points2D) {
    if (p2.point3D_id == io::kInvalidPoint3DId) continue;
    const auto pit = model.points3D.find(p2.point3D_id);
    if (pit == model.points3D.end()) continue;
    const double z = R.row(2).dot(pit->second.xyz) + image.tvec.z();
    if (z > 0 && std::isfinite(z)) depths.push_back(z);
  }
  if (static_cast<int>(depths.size()) < options.min_points) return std::nullopt;
  std::sort(depths.begin(), depths.end());
  // Linear interpolation between order statistics (numpy's default percentile method).
  const auto percentile = [&depths](double pct) {
    const double pos = pct / 100.0 * (depths.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(lo + 1, depths.size() - 1);
    return depths[lo] + (pos - lo) * (depths[hi] - depths[lo]);
  };
  const double near = percentile(options.low_percentile) * (1 - options.near_margin);
  const double far = percentile(options.high_percentile) * (1 + options.far_margin);
  if (!(near > 0 && far > near)) return std::nullopt;
  return std::make_pair(near, far);
}

}  // namespace igev::mvs
