// Parity with the authors' filter_depth on ../shared/fixtures/fusion_dtu_layout: the same inputs
// (scan/ + pred/depth_est/) and fused_reference.ply, which evaluate_mvs.py wrote for them.
#include <gtest/gtest.h>

#include <nanoflann.hpp>

#include <cmath>

#include "fusion/fusion.h"
#include "io/base/file_util.h"
#include "io/image_io.h"
#include "io/point_cloud.h"
#include "tests/testing.h"

namespace igev::fusion {
namespace {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>& points;
  size_t kdtree_get_point_count() const { return points.size(); }
  float kdtree_get_pt(size_t i, size_t dim) const { return points[i][dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3>;

struct NearestStats {
  double mean = 0;
  double max = 0;
  size_t exact = 0;  // queries whose nearest point is at distance < 1e-4
};

NearestStats MeanNearest(const std::vector<Eigen::Vector3f>& queries, const std::vector<Eigen::Vector3f>& target) {
  CloudAdaptor adaptor{target};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  NearestStats stats;
  for (const Eigen::Vector3f& q : queries) {
    uint32_t index = 0;
    float dist_sq = 0;
    tree.knnSearch(q.data(), 1, &index, &dist_sq);
    const double d = std::sqrt(static_cast<double>(dist_sq));
    stats.mean += d;
    stats.max = std::max(stats.max, d);
    stats.exact += d < 1e-4;
  }
  stats.mean /= static_cast<double>(queries.size());
  return stats;
}

FusionInput FixtureInput(const std::string& root) {
  DtuLayoutOptions layout;
  layout.scan_dir = root + "/scan";
  layout.depth_dir = root + "/pred/depth_est";
  return BuildFusionInputFromDtu(layout);
}

TEST(FusionDtu, MatchesTheAuthorsFusedCloud) {
  IGEV_SHARED_OR_SKIP(root, "fixtures/fusion_dtu_layout");
  const FusionInput input = FixtureInput(root);
  ASSERT_EQ(input.views.size(), 8u);
  const std::string out = testing::CreateTestDir("fusion_dtu");
  FusionOptions options;
  const FusionSummary summary = RunFusion(input, options, out);
  const io::PointCloud ours = io::ReadPointCloudPly(out + "/fused.ply");
  const io::PointCloud reference = io::ReadPointCloudPly(root + "/fused_reference.ply");
  ASSERT_EQ(reference.size(), 40928u);

  const double count_error = std::abs(static_cast<double>(ours.size()) - reference.size()) / reference.size();
  const double scene_depth = input.views[0].camera.depth_min();  // 425 (the near end: the stricter bound)
  const NearestStats ours_to_ref = MeanNearest(ours.points, reference.points);
  const NearestStats ref_to_ours = MeanNearest(reference.points, ours.points);
  std::printf("fusion_dtu_layout: ours %zu points, reference %zu (count error %.4f%%), t = %.6f\n", ours.size(),
              reference.size(), 100 * count_error, summary.log_scale);
  std::printf("  mean NN distance ours->ref %.3g (max %.3g, %zu of %zu exact), ref->ours %.3g (max %.3g, %zu exact);"
              " bound %.3g (0.5%% of depth %.0f)\n",
              ours_to_ref.mean, ours_to_ref.max, ours_to_ref.exact, ours.size(), ref_to_ours.mean, ref_to_ours.max,
              ref_to_ours.exact, 0.005 * scene_depth, scene_depth);
  for (const ViewFusionStats& v : summary.views) {
    std::printf("  view %s: %lld kept (%.4f), %d sources\n", v.name.c_str(), static_cast<long long>(v.kept),
                v.kept_ratio, v.num_sources);
  }
  EXPECT_LE(count_error, 0.005);
  EXPECT_LT(ours_to_ref.mean, 0.005 * scene_depth);
  EXPECT_LT(ref_to_ours.mean, 0.005 * scene_depth);
  // The reproduction is meant to be exact: same count, and (nearly) every point at the same place.
  EXPECT_EQ(ours.size(), reference.size());
  EXPECT_GE(ours_to_ref.exact, ours.size() * 999 / 1000);
  if (ours.size() == reference.size()) {
    size_t same_point = 0, same_color = 0;
    for (size_t i = 0; i < ours.size(); ++i) {
      if ((ours.points[i] - reference.points[i]).norm() < 1e-3) {
        ++same_point;
        same_color += ours.colors[i] == reference.colors[i];
      }
    }
    std::printf("  in order: %zu of %zu points within 1e-3, %zu of those with the same colour\n", same_point,
                ours.size(), same_color);
    EXPECT_GE(same_point, ours.size() * 999 / 1000);
    // JPEG decoders (PIL vs OpenCV) may differ by one level in a few pixels.
    EXPECT_GE(same_color, same_point * 99 / 100);
  }
  // Masks as the authors write them.
  for (const ViewFusionStats& v : summary.views) {
    const cv::Mat mask = io::ReadImageGray(out + "/mask/" + v.name + "_final.png");
    EXPECT_EQ(cv::countNonZero(mask), v.kept) << v.name;
    EXPECT_TRUE(FileExists(out + "/mask/" + v.name + "_geo.png"));
  }
}

TEST(FusionDtu, OnePassSearchEqualsTheAuthorsTenRounds) {
  IGEV_SHARED_OR_SKIP(root, "fixtures/fusion_dtu_layout");
  const FusionInput input = FixtureInput(root);
  FusionOptions one_pass;
  const FusionResult a = FuseDepthMaps(input, one_pass);
  FusionOptions recompute;
  recompute.dynamic_search = DynamicSearch::kRecompute;
  recompute.max_cached_views = 3;  // forces re-reads: the result must not depend on the cache
  const FusionResult b = FuseDepthMaps(input, recompute);
  std::printf("one-pass: %.3f s, %d passes; recompute: %.3f s, %d passes, %lld depth-map loads\n", a.summary.seconds,
              a.summary.passes, b.summary.seconds, b.summary.passes, static_cast<long long>(b.summary.cache.misses));
  EXPECT_EQ(a.summary.log_scale, b.summary.log_scale);
  ASSERT_EQ(a.summary.rounds.size(), 10u);
  for (size_t r = 0; r < a.summary.rounds.size(); ++r) {
    EXPECT_EQ(a.summary.rounds[r].log_scale, b.summary.rounds[r].log_scale) << r;
    EXPECT_EQ(a.summary.rounds[r].mean_kept_ratio, b.summary.rounds[r].mean_kept_ratio) << r;
  }
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  for (size_t i = 0; i < a.cloud.size(); ++i) ASSERT_EQ(a.cloud.points[i], b.cloud.points[i]) << i;
  EXPECT_EQ(a.summary.passes, 2);
  EXPECT_EQ(b.summary.passes, 10);
}

}  // namespace
}  // namespace igev::fusion
