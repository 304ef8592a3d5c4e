#include "fusion/cloud_render.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "fusion/fusion_input.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "tests/testing.h"

namespace igev::fusion {
namespace {

Eigen::Matrix3d TestK() {
  Eigen::Matrix3d K;
  K << 100, 0, 50, 0, 100, 40, 0, 0, 1;
  return K;
}

// A 1 x 1 square of points at depth `z`, `n` x `n` samples, all of one colour.
void AddSquare(io::PointCloud* cloud, float z, int n, std::array<uint8_t, 3> rgb) {
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      cloud->points.emplace_back(-0.5f + static_cast<float>(i) / (n - 1), -0.4f + 0.8f * j / (n - 1), z);
      cloud->colors.push_back(rgb);
    }
  }
}

TEST(CloudRender, ZBufferKeepsTheNearestAndLeavesBackground) {
  io::PointCloud cloud;
  AddSquare(&cloud, 4.f, 60, {200, 10, 10});  // far, red, covers x in 50 +- 12.5 px
  AddSquare(&cloud, 2.f, 60, {10, 200, 10});  // near, green, covers x in 50 +- 25 px
  AddSquare(&cloud, -2.f, 60, {10, 10, 200}); // behind the camera: never drawn
  CloudRenderOptions options;
  options.point_radius = 1;
  const cv::Mat image = RenderPointCloud(cloud, TestK(), Eigen::Matrix4d::Identity(), 100, 80, options);
  ASSERT_EQ(image.type(), CV_8UC3);
  ASSERT_EQ(image.cols, 100);
  ASSERT_EQ(image.rows, 80);
  EXPECT_EQ(image.at<cv::Vec3b>(40, 50), cv::Vec3b(10, 200, 10));    // nearer square wins (RGB)
  EXPECT_EQ(image.at<cv::Vec3b>(40, 70), cv::Vec3b(10, 200, 10));    // only the near square reaches here
  EXPECT_EQ(image.at<cv::Vec3b>(2, 2), cv::Vec3b(255, 255, 255));    // background
  EXPECT_EQ(image.at<cv::Vec3b>(40, 95), cv::Vec3b(255, 255, 255));
  int blue = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) blue += image.at<cv::Vec3b>(y, x) == cv::Vec3b(10, 10, 200);
  }
  EXPECT_EQ(blue, 0);
}

TEST(CloudRender, ShadingDarkensGrazingNormals) {
  io::PointCloud cloud;
  AddSquare(&cloud, 2.f, 40, {200, 200, 200});
  cloud.normals.assign(cloud.size(), Eigen::Vector3f(0, 0, -1));  // facing the camera
  for (size_t i = 0; i < cloud.size(); i += 2) cloud.normals[i] = Eigen::Vector3f(1, 0, 0);  // grazing
  CloudRenderOptions options;
  options.shading = 1.0;
  options.point_radius = 0;
  const cv::Mat image = RenderPointCloud(cloud, TestK(), Eigen::Matrix4d::Identity(), 100, 80, options);
  int bright = 0, dark = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      if (p == cv::Vec3b(255, 255, 255)) continue;
      bright += p[0] > 190;
      dark += p[0] < 60;
    }
  }
  EXPECT_GT(bright, 50);
  EXPECT_GT(dark, 50);
}

TEST(CloudRender, TilesViewsAndWritesPng) {
  io::PointCloud cloud;
  AddSquare(&cloud, 2.f, 50, {90, 90, 220});
  std::vector<FusionView> views(4);
  for (size_t i = 0; i < views.size(); ++i) {
    views[i].name = "v" + std::to_string(i);
    views[i].camera.intrinsic = TestK();
    views[i].camera.extrinsic(0, 3) = 0.1 * static_cast<double>(i);
    views[i].camera_width = 100;
    views[i].camera_height = 80;
  }
  CloudRenderOptions options;
  options.max_size = 200;  // K scaled by 2
  options.num_views = 3;
  const std::string dir = testing::CreateTestDir("cloud_render");
  const std::string path = dir + "/preview.png";
  WriteCloudPreview(path, cloud, views, options);
  const cv::Mat png = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.rows, 160);
  EXPECT_EQ(png.cols, 3 * 200 + 2 * 4);
  // Centre of the first tile shows the square (BGR in the file).
  EXPECT_EQ(png.at<cv::Vec3b>(80, 100), cv::Vec3b(220, 90, 90));

  std::vector<FusionView> unknown(1);
  unknown[0].image_path = dir + "/missing.png";
  EXPECT_THROW(RenderCloudFromViews(cloud, unknown, options), Error);
  options.shading = 2;
  EXPECT_THROW(RenderPointCloud(cloud, TestK(), Eigen::Matrix4d::Identity(), 10, 10, options), Error);
}

}  // namespace
}  // namespace igev::fusion
