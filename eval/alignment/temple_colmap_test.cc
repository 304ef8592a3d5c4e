// Real data: the whole SfM + alignment path. COLMAP (the real binary, CPU) reconstructs a subset of
// the Middlebury temple ring, and the model is aligned to the benchmark's templeR_par.txt cameras.
//
// Default (CI): 12 consecutive views (13..24: the file numbering jumps at 5/6 and 12/13, where
// neighbours share almost no matches), sequential matcher, about a minute on 2 cores.
// IGEV_ALIGN_TEMPLE_FULL=1: all 47 images with the exhaustive matcher (a few minutes).
// IGEV_ALIGN_TEMPLE_MODEL=<dir>: skip COLMAP and align an existing model of the temple ring.
// The test directory is kept with IGEV_KEEP_TEST_DIRS=1 (alignment.json / alignment.md inside).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "eval/alignment/align.h"
#include "io/base/file_util.h"
#include "io/colmap_model.h"
#include "tests/testing.h"

namespace igev::align {
namespace {
namespace fs = std::filesystem;

bool EnvFlag(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && std::string(v) == "1";
}

int Run(const std::string& command) {
  std::fprintf(stderr, "+ %s\n", command.c_str());
  return std::system(command.c_str());
}

// Runs COLMAP on `images` (a folder) into `work` (full: all images, exhaustive matching,
// self-calibration); returns the model folder with the most images.
std::string RunColmap(const std::string& images, const std::string& work, bool full) {
  const std::string db = JoinPath(work, "database.db");
  const std::string sparse = JoinPath(work, "sparse");
  CreateDirs(sparse);
  const std::string log = " >> " + JoinPath(work, "colmap.log") + " 2>&1";
  // A hard limit per step so that a stuck mapper cannot hang CI.
  const std::string colmap = "timeout 300 colmap ";
  // Small subsets need the focal length as a prior (COLMAP otherwise guesses 1.2 * max(width,
  // height) = 768 px against the true ~1523 px, every pair is "uncalibrated" and the mapper finds
  // no initial pair); the values are the par file's (fx+fy)/2 and principal point, still refined
  // by bundle adjustment except the principal point. The full run self-calibrates.
  const std::string camera = full ? std::string() : " --ImageReader.camera_params 1523.15,302.32,246.87,0";
  EXPECT_EQ(Run(colmap + "feature_extractor --database_path " + db + " --image_path " + images +
                " --ImageReader.single_camera 1 --ImageReader.camera_model SIMPLE_RADIAL" + camera +
                " --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads 2" + log),
            0);
  if (full) {
    EXPECT_EQ(Run(colmap + "exhaustive_matcher --database_path " + db +
                  " --SiftMatching.use_gpu 0 --SiftMatching.num_threads 2" + log),
              0);
  } else {
    EXPECT_EQ(Run(colmap + "sequential_matcher --database_path " + db +
                  " --SiftMatching.use_gpu 0 --SiftMatching.num_threads 2 --SequentialMatching.overlap 6" + log),
              0);
  }
  EXPECT_EQ(Run(colmap + "mapper --database_path " + db + " --image_path " + images + " --output_path " + sparse +
                " --Mapper.num_threads 2 --Mapper.min_model_size 6" + log),
            0);
  std::string best;
  size_t best_images = 0;
  for (const auto& entry : fs::directory_iterator(sparse)) {
    if (!entry.is_directory()) continue;
    const io::SparseModel model = io::ReadSparseModel(entry.path().string());
    if (model.images.size() > best_images) {
      best_images = model.images.size();
      best = entry.path().string();
    }
  }
  return best;
}

TEST(TempleRing, ColmapModelAlignsToParCameras) {
  IGEV_SHARED_OR_SKIP(data, "data/middlebury-mvs-templeRing");
  const std::string par = JoinPath(data, "templeR_par.txt");
  const std::string work = testing::CreateTestDir("temple_colmap");

  std::string model_dir;
  size_t num_input = 0;
  if (const char* model_env = std::getenv("IGEV_ALIGN_TEMPLE_MODEL")) {
    model_dir = model_env;
    num_input = 47;
  } else {
    if (std::system("colmap help > /dev/null 2>&1") != 0) {
      GTEST_SKIP() << "the colmap binary is not installed (Debian package colmap)";
    }
    const bool full = EnvFlag("IGEV_ALIGN_TEMPLE_FULL");
    std::string images = data;
    num_input = 47;
    if (!full) {
      images = JoinPath(work, "images");
      CreateDirs(images);
      num_input = 0;
      for (int i = 13; i <= 24; ++i) {
        char name[64];
        std::snprintf(name, sizeof(name), "templeR%04d.png", i);
        fs::copy_file(JoinPath(data, name), JoinPath(images, name));
        ++num_input;
      }
    }
    model_dir = RunColmap(images, work, full);
  }
  ASSERT_FALSE(model_dir.empty()) << "COLMAP produced no model; see " << work << "/colmap.log";

  AlignOptions options;
  options.model_path = model_dir;
  options.reference_path = par;
  options.output_dir = JoinPath(work, "aligned");
  const AlignResult result = AlignReconstruction(options);

  std::vector<double> center, angle;
  for (const auto& e : result.cameras.errors) {
    center.push_back(e.center_error);
    angle.push_back(e.angular_error_deg);
  }
  const ErrorStats c = ComputeErrorStats(center);
  const ErrorStats a = ComputeErrorStats(angle);
  // scene_size: spread of the matched cameras (an arc for the subset); the ring radius uses all 47.
  const double radius = result.cameras.scene_size;
  std::vector<Eigen::Vector3d> ring;
  for (const auto& camera : ReadMiddleburyPar(par)) ring.push_back(camera.Center());
  const double ring_radius = SceneSize(ring);
  std::fprintf(stderr,
               "temple ring: %zu of %zu images registered and matched, scene size %.5f, ring radius %.5f, scale %.6f, "
               "outliers %d\n  centre error median %.3g (%.3g%% of the scene size, %.3g%% of the ring radius), max "
               "%.3g; angle median %.3g deg, max %.3g deg\n",
               result.cameras.errors.size(), num_input, radius, ring_radius, result.transform.scale,
               result.cameras.num_outliers, c.median, 100 * c.median / radius, 100 * c.median / ring_radius, c.max,
               a.median, a.max);
  RecordProperty("median_center_error", std::to_string(c.median));
  RecordProperty("median_center_error_ring_relative", std::to_string(c.median / ring_radius));
  RecordProperty("median_angular_error_deg", std::to_string(a.median));

  // Every registered image has a par camera, and most inputs register.
  EXPECT_TRUE(result.unmatched_model.empty());
  EXPECT_GE(result.cameras.errors.size(), num_input * 3 / 4);
  // With all 47 images the median centre error is about 0.2% of the ring radius; the bound catches a
  // broken pose convention, matching or estimation. The angular error is dominated by COLMAP's
  // fixed principal point (320, 240) against the calibrated (302.3, 246.9), about 0.7 deg; with the
  // calibrated K held fixed it drops to about 0.2 deg.
  EXPECT_LT(c.median / radius, 0.01);
  EXPECT_LT(a.median, 2.0);
  EXPECT_LE(result.cameras.num_outliers, static_cast<int>(result.cameras.errors.size()) / 4);
  EXPECT_TRUE(FileExists(JoinPath(options.output_dir, "alignment.json")));
}

}  // namespace
}  // namespace igev::align
