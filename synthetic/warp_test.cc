// The ground-truth warping check: a noise-free Lambertian render of one view, warped into another view
// with the ground-truth depth and cameras, reproduces that view on co-visible pixels.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "io/base/logging.h"
#include "synthetic/camera_effects.h"
#include "synthetic/ground_truth.h"
#include "synthetic/renderer.h"

namespace igev::synthetic {
namespace {

struct Fixture {
  Scene scene;
  Lighting lighting;
  std::vector<PinholeCamera> cameras;
};

Fixture MakeFixture() {
  Fixture f;
  TextureBankOptions texture_options;
  texture_options.size = 256;
  TextureBank bank(texture_options);
  Rng rng(11);
  TabletopSceneOptions scene_options;
  scene_options.min_objects = scene_options.max_objects = 12;
  scene_options.floor_size = 10;  // walls beyond the camera ring
  f.scene = GenerateTabletopScene(scene_options, bank, rng);
  f.lighting = RandomLighting(f.scene, false, rng);
  RingRigOptions rig;
  rig.num_views = 12;
  rig.radius = 3.5;
  rig.min_elevation_deg = rig.max_elevation_deg = 35;
  f.cameras = MakeRingRig(rig, f.scene.focus.cast<double>(), 320, 240,
                          IntrinsicsFromFov(320, 240, 60), rng);
  return f;
}

cv::Mat CleanImage(const Renderer& renderer, const PinholeCamera& camera, const Lighting& lighting,
                   cv::Mat* depth) {
  RenderOptions options;
  const RenderedView view = renderer.Render(camera, lighting, options);
  *depth = view.depth;
  Rng unused(0);
  cv::Mat image;
  ApplyCameraEffects(view.radiance, lighting.NominalExposure(), CameraEffects{}, unused).convertTo(image, CV_32FC3,
                                                                                                    1.0 / 255);
  return image;
}

// Mean absolute colour difference (0..1) over valid pixels; also the valid count.
double MeanError(const cv::Mat& a, const WarpResult& warp, int* count) {
  double sum = 0;
  *count = 0;
  for (int row = 0; row < a.rows; ++row) {
    for (int col = 0; col < a.cols; ++col) {
      if (!warp.valid.at<uint8_t>(row, col)) continue;
      const cv::Vec3f d = a.at<cv::Vec3f>(row, col) - warp.image.at<cv::Vec3f>(row, col);
      sum += (std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2])) / 3;
      ++*count;
    }
  }
  return *count > 0 ? sum / *count : 1e9;
}

TEST(GroundTruthWarp, NoiseFreeViewsAreConsistent) {
  const Fixture f = MakeFixture();
  const Renderer renderer(f.scene);
  cv::Mat ref_depth, src_depth;
  const cv::Mat ref = CleanImage(renderer, f.cameras[0], f.lighting, &ref_depth);
  const cv::Mat src = CleanImage(renderer, f.cameras[1], f.lighting, &src_depth);
  const WarpResult warp = WarpWithDepth(src, f.cameras[1], src_depth, f.cameras[0], ref_depth);
  int count = 0;
  const double error = MeanError(ref, warp, &count);
  std::vector<float> errors;
  for (int row = 0; row < ref.rows; ++row) {
    for (int col = 0; col < ref.cols; ++col) {
      if (!warp.valid.at<uint8_t>(row, col)) continue;
      const cv::Vec3f d = ref.at<cv::Vec3f>(row, col) - warp.image.at<cv::Vec3f>(row, col);
      errors.push_back((std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2])) / 3);
    }
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  const double p90 = errors[errors.size() * 9 / 10];
  LOG_INFO << "warp 1 -> 0: " << count << " co-visible pixels, mean " << error * 255 << ", median " << median * 255
           << ", p90 " << p90 * 255 << " (8-bit levels)";
  EXPECT_GT(count, ref.rows * ref.cols / 4);
  // What remains is texture resampling (bilinear + different mip levels per view) on textures with
  // detail at the pixel scale; geometry and shading are exact.
  EXPECT_LT(median, 5.0 / 255);
  EXPECT_LT(error, 8.0 / 255);

  // Control: the same warp with the source camera turned by 0.5 degrees must fail clearly.
  PinholeCamera wrong = f.cameras[1];
  Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
  turn.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  wrong.cam_from_world = turn * wrong.cam_from_world;
  const WarpResult bad = WarpWithDepth(src, wrong, src_depth, f.cameras[0], ref_depth, 0.05);
  int bad_count = 0;
  const double bad_error = MeanError(ref, bad, &bad_count);
  LOG_INFO << "with a 0.5 degree pose error: mean " << bad_error * 255;
  EXPECT_GT(bad_error, 2.5 * error);
}

TEST(GroundTruthWarp, ViewPairsPreferRingNeighbours) {
  const Fixture f = MakeFixture();
  const Renderer renderer(f.scene);
  std::vector<cv::Mat> depths;
  for (const auto& camera : f.cameras) depths.push_back(renderer.RenderDepth(camera));
  for (size_t v = 0; v < depths.size(); ++v) {
    EXPECT_GT(cv::countNonZero(depths[v] > 0), depths[v].rows * depths[v].cols / 3) << "view " << v;
  }
  const auto pairs = ComputeViewPairs(f.cameras, depths, 4);
  ASSERT_EQ(pairs.size(), 12u);
  for (int v = 0; v < 12; ++v) {
    ASSERT_GE(pairs[v].sources.size(), 2u);
    const int a = pairs[v].sources[0].first, b = pairs[v].sources[1].first;
    // 30 degrees apart: the two ring neighbours score best.
    const int n1 = (v + 1) % 12, n2 = (v + 11) % 12;
    EXPECT_TRUE((a == n1 && b == n2) || (a == n2 && b == n1)) << "view " << v << ": " << a << ", " << b;
    EXPECT_GE(pairs[v].sources[0].second, pairs[v].sources[1].second);
  }
}

}  // namespace
}  // namespace igev::synthetic
