// Layouts of the written sets (DTU training / test, demo) and determinism by seed.
#include <algorithm>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "io/base/file_util.h"
#include "io/colmap_model.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"
#include "synthetic/datasets.h"
#include "tests/testing.h"

namespace igev::synthetic {
namespace {

MvsSetOptions SmallMvsOptions(const std::string& name) {
  MvsSetOptions options;
  options.output_dir = igev::testing::CreateTestDir(name);
  options.num_scenes = 1;
  options.num_views = 5;
  options.num_lights = 2;
  options.width = 160;
  options.height = 128;
  options.scene.min_objects = options.scene.max_objects = 6;
  options.textures.size = 128;
  options.render.supersample = 1;
  return options;
}

TEST(MvsSet, TrainLayoutFollowsTheAuthorsConventions) {
  const MvsSetOptions options = SmallMvsOptions("synthetic_mvs_train");
  GenerateMvsSet(options);
  const std::string& out = options.output_dir;
  EXPECT_TRUE(FileExists(out + "/Rectified/scan1_train/rect_001_0_r5000.png"));
  EXPECT_TRUE(FileExists(out + "/Rectified/scan1_train/rect_005_1_r5000.png"));
  EXPECT_EQ(io::ReadPairFile(out + "/Cameras_1/pair.txt").size(), 5u);
  EXPECT_EQ(ReadFileText(out + "/scans.txt"), "scan1\n");
  for (int v = 0; v < 5; ++v) {
    char name[64];
    std::snprintf(name, sizeof(name), "/Cameras_1/scan1_train/%08d_cam.txt", v);
    const io::MvsnetCamera cam = io::ReadMvsnetCamera(out + name);
    // The authors' 1/4 convention: x4 gives the K of the 160x128 images (centre (w-1)/2).
    EXPECT_NEAR(cam.intrinsic(0, 2) * 4, 0.5 * (160 - 1), 1e-9);
    EXPECT_NEAR(cam.intrinsic(1, 2) * 4, 0.5 * (128 - 1), 1e-9);
    EXPECT_LT(cam.depth_min(), cam.depth_max());
    std::snprintf(name, sizeof(name), "/Depths_raw/scan1/depth_map_%04d.pfm", v);
    const cv::Mat raw = io::ReadPfm(out + name);
    std::snprintf(name, sizeof(name), "/Depths_raw/scan1/depth_visual_%04d.png", v);
    const cv::Mat raw_mask = io::ReadImageGray(out + name);
    ASSERT_EQ(raw.size(), cv::Size(2 * (160 + 160), 2 * (128 + 88)));
    // dtu_yao.py: nearest resize to half size, centre crop to the image size.
    cv::Mat half, half_mask;
    cv::resize(raw, half, cv::Size(raw.cols / 2, raw.rows / 2), 0, 0, cv::INTER_NEAREST);
    cv::resize(raw_mask, half_mask, cv::Size(raw.cols / 2, raw.rows / 2), 0, 0, cv::INTER_NEAREST);
    const cv::Rect crop((half.cols - 160) / 2, (half.rows - 128) / 2, 160, 128);
    const cv::Mat depth = half(crop), mask = half_mask(crop);
    EXPECT_EQ(cv::countNonZero((mask > 10) != (depth > 0)), 0);
    EXPECT_GT(cv::countNonZero(depth > 0), 160 * 128 / 2);
    double lo, hi;
    cv::minMaxLoc(depth, &lo, &hi, nullptr, nullptr, depth > 0);
    EXPECT_GE(lo, cam.depth_min());
    EXPECT_LE(hi, cam.depth_max());
  }
}

TEST(MvsSet, TestLayoutIsReadableAsADtuScan) {
  MvsSetOptions options = SmallMvsOptions("synthetic_mvs_test");
  options.layout = MvsLayout::kTest;
  GenerateMvsSet(options);
  const std::string scan = options.output_dir + "/scan1";
  EXPECT_TRUE(FileExists(io::FindMvsnetImagePath(scan, 4)));
  const io::MvsnetCamera cam = io::ReadMvsnetCamera(io::FindMvsnetCameraPath(scan, 0));
  EXPECT_NEAR(cam.intrinsic(0, 2), 0.5 * (160 - 1), 1e-9);  // full resolution
  const auto pairs = io::ReadPairFile(scan + "/pair.txt");
  ASSERT_EQ(pairs.size(), 5u);
  EXPECT_GE(pairs[0].sources.size(), 2u);
  EXPECT_EQ(io::ReadPfm(scan + "/depth_gt/00000002.pfm").size(), cv::Size(160, 128));
  EXPECT_TRUE(FileExists(scan + "/gt_points.ply"));
}

std::vector<std::string> ListFiles(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files.push_back(std::filesystem::relative(e.path(), dir).string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

DemoSceneOptions SmallDemo(const std::string& name, uint64_t seed) {
  DemoSceneOptions options;
  options.output_dir = igev::testing::CreateTestDir(name);
  options.num_views = 4;
  options.width = 160;
  options.height = 120;
  options.seed = seed;
  return options;
}

TEST(DemoScene, SameSeedGivesIdenticalBytes) {
  const DemoSceneOptions a = SmallDemo("synthetic_demo_a", 5), b = SmallDemo("synthetic_demo_b", 5),
                         c = SmallDemo("synthetic_demo_c", 6);
  GenerateDemoScene(a);
  GenerateDemoScene(b);
  GenerateDemoScene(c);
  const auto files = ListFiles(a.output_dir);
  ASSERT_EQ(files, ListFiles(b.output_dir));
  EXPECT_GT(files.size(), 15u);
  for (const auto& file : files) {
    EXPECT_EQ(ReadFileBytes(a.output_dir + "/" + file), ReadFileBytes(b.output_dir + "/" + file)) << file;
  }
  EXPECT_NE(ReadFileBytes(a.output_dir + "/images/00000000.jpg"), ReadFileBytes(c.output_dir + "/images/00000000.jpg"));
  // The ground-truth COLMAP model is complete and consistent.
  const io::SparseModel model = io::ReadSparseModel(a.output_dir + "/sparse_gt");
  model.Validate(a.output_dir + "/sparse_gt");
  EXPECT_EQ(model.images.size(), 4u);
  EXPECT_GT(model.points3D.size(), 50u);
  const io::MvsnetCamera cam = io::ReadMvsnetCamera(a.output_dir + "/cams/00000000_cam.txt");
  EXPECT_NEAR(model.cameras.at(1).params[2], cam.intrinsic(0, 2) + 0.5, 1e-9);  // COLMAP's half-pixel shift
}

}  // namespace
}  // namespace igev::synthetic
