// Stereo ground truth: in a generated Scene Flow-layout pair, the right image sampled at x - d
// reproduces the left image, and the disparities span the requested range. Also the flying scenes'
// slanted boards, which only the stereo sets use.
#include <cmath>

#include <gtest/gtest.h>

#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "synthetic/datasets.h"
#include "synthetic/scene.h"
#include "tests/testing.h"

namespace igev::synthetic {
namespace {

TEST(StereoSet, RightImageAtDisparityReproducesLeft) {
  StereoSetOptions options;
  options.output_dir = igev::testing::CreateTestDir("synthetic_stereo");
  options.num_scenes = 1;
  options.frames_per_scene = 2;
  options.width = 320;
  options.height = 240;
  options.seed = 3;
  options.scene.min_objects = options.scene.max_objects = 15;
  options.textures.size = 256;
  options.render.supersample = 1;
  options.min_max_disparity = 60;
  options.max_max_disparity = 90;
  GenerateStereoSet(options);
  const std::string scene = options.output_dir + "/%s/TRAIN/A/0000/%s/0001.%s";
  auto path = [&](const char* kind, const char* side, const char* ext) {
    char buffer[512];
    std::snprintf(buffer, sizeof(buffer), scene.c_str(), kind, side, ext);
    return std::string(buffer);
  };
  for (const char* pass : {"frames_cleanpass", "frames_finalpass"}) {
    EXPECT_TRUE(FileExists(path(pass, "left", "png")));
    EXPECT_TRUE(FileExists(path(pass, "right", "png")));
  }
  EXPECT_TRUE(FileExists(options.output_dir + "/camera_data/TRAIN/A/0000/camera_data.txt"));
  const cv::Mat left = io::ReadImageRgb(path("frames_cleanpass", "left", "png"));
  const cv::Mat right = io::ReadImageRgb(path("frames_cleanpass", "right", "png"));
  const cv::Mat disparity = io::ReadPfm(path("disparity", "left", "pfm"));
  const cv::Mat right_disparity = io::ReadPfm(path("disparity", "right", "pfm"));
  ASSERT_EQ(disparity.size(), left.size());
  double max_disparity = 0, error_sum = 0;
  int count = 0, occluded = 0;
  for (int row = 0; row < left.rows; ++row) {
    for (int col = 0; col < left.cols; ++col) {
      const float d = disparity.at<float>(row, col);
      ASSERT_TRUE(std::isfinite(d) && d > 0) << "every ray hits the room";
      max_disparity = std::max<double>(max_disparity, d);
      const double x = col - d;
      const int x0 = static_cast<int>(std::floor(x));
      if (x0 < 0 || x0 + 1 >= right.cols) continue;
      // Visible in the right view: the right disparities around x - d agree (left-right check).
      if (std::abs(right_disparity.at<float>(row, x0) - d) > 0.5f ||
          std::abs(right_disparity.at<float>(row, x0 + 1) - d) > 0.5f) {
        ++occluded;
        continue;
      }
      const double f = x - x0;
      for (int c = 0; c < 3; ++c) {
        const double sample = (1 - f) * right.at<cv::Vec3b>(row, x0)[c] + f * right.at<cv::Vec3b>(row, x0 + 1)[c];
        error_sum += std::abs(sample - left.at<cv::Vec3b>(row, col)[c]) / 3;
      }
      ++count;
    }
  }
  const double mean_error = error_sum / count;
  LOG_INFO << "stereo check: " << count << " matched pixels, " << occluded << " occluded, mean error " << mean_error
           << " levels, max disparity " << max_disparity;
  EXPECT_GT(count, left.rows * left.cols / 2);
  EXPECT_LT(mean_error, 6.0);
  EXPECT_GE(max_disparity, 59.9);
  EXPECT_LE(max_disparity, 90.1);

  // Control: a one-pixel shift of the disparity must make the error clearly larger.
  double shifted_sum = 0;
  int shifted_count = 0;
  for (int row = 0; row < left.rows; ++row) {
    for (int col = 0; col < left.cols; ++col) {
      const int x = static_cast<int>(std::lround(col - disparity.at<float>(row, col))) - 2;
      if (x < 0 || x >= right.cols) continue;
      for (int c = 0; c < 3; ++c) shifted_sum += std::abs(right.at<cv::Vec3b>(row, x)[c] - left.at<cv::Vec3b>(row, col)[c]) / 3.0;
      ++shifted_count;
    }
  }
  EXPECT_GT(shifted_sum / shifted_count, 1.5 * mean_error);
}

TEST(FlyingScene, SlantedPlanesAreAddedWithoutChangingTheRestAndFaceTheCamera) {
  TextureBankOptions texture_options;
  texture_options.size = 64;
  TextureBank bank(texture_options);
  FlyingSceneOptions plain;
  plain.min_objects = plain.max_objects = 5;
  FlyingSceneOptions slanted = plain;
  slanted.max_slanted_planes = 3;
  int boards = 0;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    Rng rng_a(seed), rng_b(seed);
    const Scene a = GenerateFlyingScene(plain, bank, rng_a);
    const Scene b = GenerateFlyingScene(slanted, bank, rng_b);
    ASSERT_GE(b.objects.size(), a.objects.size());
    ASSERT_LE(b.objects.size(), a.objects.size() + 3);
    for (size_t i = 0; i < a.objects.size(); ++i) {
      EXPECT_EQ(a.objects[i].shape, b.objects[i].shape);
      EXPECT_EQ(a.objects[i].position, b.objects[i].position) << "seed " << seed << " object " << i;
    }
    for (size_t i = a.objects.size(); i < b.objects.size(); ++i, ++boards) {
      const SceneObject& board = b.objects[i];
      EXPECT_EQ(board.shape, ShapeKind::kPlane);
      // The camera sits at the origin looking along +y: the board's normal points back at it (its y is
      // -cos(yaw) cos(pitch), at most -cos 70 cos 55 = -0.196), and no corner comes nearer than half
      // the nearest object depth.
      EXPECT_LT((board.world_from_object * Eigen::Vector3f::UnitZ()).y(), -0.19f);
      for (const auto& v : board.mesh.vertices) {
        EXPECT_GE((board.world_from_object * v + board.position).y(), 0.5f * plain.min_depth - 1e-3f);
      }
    }
  }
  EXPECT_GT(boards, 4) << "8 scenes with up to 3 boards each";
}

}  // namespace
}  // namespace igev::synthetic
