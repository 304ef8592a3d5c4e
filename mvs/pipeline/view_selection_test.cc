#include "mvs/pipeline/view_selection.h"

#include <gtest/gtest.h>

#include <cmath>

#include "io/base/check.h"

namespace igev::mvs {
namespace {

// Cameras on a circle of radius 10 around the origin, every `step_deg` degrees, looking at the
// origin; sparse points on a small grid near the origin, seen by every camera.
io::SparseModel MakeRing(int num_cameras, double step_deg) {
  io::SparseModel model;
  io::Camera cam;
  cam.camera_id = 1;
  cam.model_id = 1;
  cam.width = 640;
  cam.height = 480;
  cam.params = {500, 500, 320, 240};
  model.cameras[1] = cam;
  for (int i = 0; i < num_cameras; ++i) {
    const double a = i * step_deg * M_PI / 180.0;
    const Eigen::Vector3d center(10 * std::sin(a), 0, -10 * std::cos(a));
    // z axis towards the origin, y down.
    const Eigen::Vector3d z = (-center).normalized();
    const Eigen::Vector3d y(0, 1, 0);
    const Eigen::Vector3d x = y.cross(z);
    Eigen::Matrix3d R;
    R.row(0) = x;
    R.row(1) = y;
    R.row(2) = z;
    io::Image im;
    im.image_id = i + 1;
    im.camera_id = 1;
    im.name = "im" + std::to_string(i) + ".png";
    const Eigen::Quaterniond q(R);
    im.qvec = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    im.tvec = -R * center;
    model.images[im.image_id] = im;
  }
  io::point3D_t pid = 1;
  for (int gx = -2; gx <= 2; ++gx) {
    for (int gy = -2; gy <= 2; ++gy) {
      io::Point3D p;
      p.point3D_id = pid;
      p.xyz = Eigen::Vector3d(0.3 * gx, 0.3 * gy, 0.1 * (gx + gy));
      for (auto& [id, im] : model.images) {
        io::Point2D p2;
        p2.point3D_id = pid;
        p.track.push_back({id, static_cast<uint32_t>(im.points2D.size())});
        im.points2D.push_back(p2);
      }
      model.points3D[pid] = p;
      ++pid;
    }
  }
  return model;
}

std::vector<io::image_t> Ids(const io::SparseModel& model) {
  std::vector<io::image_t> ids;
  for (const auto& [id, im] : model.images) ids.push_back(id);
  return ids;
}

TEST(ViewSelection, PrefersFiveDegreeParallax) {
  // Cameras every 2.5 degrees: the neighbour 2 steps away (5 deg) must outscore the adjacent one
  // (2.5 deg, sigma1 = 1 penalises it strongly) and the one 4 steps away (10 deg, sigma2 = 10).
  const io::SparseModel model = MakeRing(9, 2.5);
  ViewSelectionOptions options;
  const auto pairs = SelectSourceViews(model, Ids(model), options);
  ASSERT_EQ(pairs.size(), 9u);
  const auto& ref = pairs[4];
  ASSERT_FALSE(ref.sources.empty());
  EXPECT_TRUE(ref.sources[0].first == 2 || ref.sources[0].first == 6) << ref.sources[0].first;
  // Symmetric pair scores, within rounding.
  double s46 = 0, s64 = 0;
  for (const auto& [j, s] : pairs[4].sources) if (j == 6) s46 = s;
  for (const auto& [j, s] : pairs[6].sources) if (j == 4) s64 = s;
  EXPECT_NEAR(s46, s64, 1e-9);
  // Exactly theta0 for every point would give 25 (one per point); points off-centre lower it.
  EXPECT_GT(s46, 20.0);
  EXPECT_LE(s46, 25.0 + 1e-9);
}

TEST(ViewSelection, CapsAndSortsSources) {
  const io::SparseModel model = MakeRing(12, 5.0);
  ViewSelectionOptions options;
  options.max_sources = 3;
  const auto pairs = SelectSourceViews(model, Ids(model), options);
  for (const auto& p : pairs) {
    ASSERT_EQ(p.sources.size(), 3u);
    for (size_t k = 1; k < p.sources.size(); ++k) EXPECT_GE(p.sources[k - 1].second, p.sources[k].second);
    for (const auto& s : p.sources) EXPECT_NE(s.first, p.ref_id);
  }
}

TEST(ViewSelection, ImageWithoutCovisibilityGetsNoSources) {
  io::SparseModel model = MakeRing(4, 5.0);
  // Image 4 observes nothing.
  for (auto& [pid, p] : model.points3D) {
    p.track.erase(std::remove_if(p.track.begin(), p.track.end(), [](const io::TrackElement& e) { return e.image_id == 4; }),
                  p.track.end());
  }
  const auto pairs = SelectSourceViews(model, Ids(model), ViewSelectionOptions());
  EXPECT_TRUE(pairs[3].sources.empty());
  EXPECT_EQ(pairs[0].sources.size(), 2u);
}

TEST(ViewSelection, UnknownImageIdThrows) {
  const io::SparseModel model = MakeRing(3, 5.0);
  EXPECT_THROW(SelectSourceViews(model, {1, 2, 99}, ViewSelectionOptions()), igev::Error);
}

TEST(DepthRange, CoversObservedPointsWithMargin) {
  const io::SparseModel model = MakeRing(3, 5.0);
  DepthRangeOptions options;
  options.low_percentile = 0;
  options.high_percentile = 100;
  options.near_margin = 0.1;
  options.far_margin = 0.1;
  const auto range = ComputeDepthRange(model, 1, options);
  ASSERT_TRUE(range.has_value());
  // Camera 1 sits at (0,0,-10) looking along +z: point depths are 10 + z with z in [-0.4, 0.4].
  EXPECT_NEAR(range->first, 9.6 * 0.9, 1e-9);
  EXPECT_NEAR(range->second, 10.4 * 1.1, 1e-9);
}

TEST(DepthRange, TooFewPointsGivesNothing) {
  const io::SparseModel model = MakeRing(3, 5.0);
  DepthRangeOptions options;
  options.min_points = 26;  // the image sees 25
  EXPECT_FALSE(ComputeDepthRange(model, 1, options).has_value());
}

}  // namespace
}  // namespace igev::mvs
