// RunReconstruction end to end on the synthetic demo's photos: real COLMAP, the network with the
// fixture's random weights at a tiny working size, fusion and meshing; stopping after a stage; a
// rerun that resumes.
#include "mvs/pipeline/reconstruction.h"

#include <gtest/gtest.h>

#include <string>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "mvs/pipeline/demo_images_testing.h"
#include "tests/testing.h"

namespace igev::mvs {
namespace {

TEST(RunReconstruction, StagesStopAfterAndResume) {
  if (!ColmapAvailable()) GTEST_SKIP() << "the colmap binary is not installed (Debian package colmap)";
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  const std::string dir = igev::testing::CreateTestDir("reconstruction");
  ReconstructionOptions job;
  job.images_dir = RenderDemoImages(dir);
  job.workspace = JoinPath(dir, "ws");
  job.colmap.num_threads = 2;
  job.colmap.sift_max_num_features = 2048;
  job.depth.weights = weights;
  job.depth.width = 128;
  job.depth.height = 96;
  job.depth.iterations = 1;
  job.depth.num_views = 3;
  job.depth.num_threads = 2;
  job.mesh.depth = 6;

  // Stopped after COLMAP: the undistorted model and nothing of the later stages.
  job.stop_after = "sparse";
  const ReconstructionResult sparse = RunReconstruction(job);
  ASSERT_EQ(sparse.stage_times.size(), 1u);
  EXPECT_EQ(sparse.stage_times[0].first, "COLMAP sparse reconstruction");
  EXPECT_TRUE(DirExists(JoinPath(job.workspace, "sparse")));
  EXPECT_FALSE(DirExists(JoinPath(job.workspace, "depth_maps")));
  EXPECT_TRUE(sparse.depth.empty());
  EXPECT_FALSE(sparse.fused);

  // The whole job: four stages, a depth map per registered view, a cloud and a mesh.
  job.stop_after.clear();
  const ReconstructionResult full = RunReconstruction(job);
  ASSERT_EQ(full.stage_times.size(), 4u);
  EXPECT_EQ(full.stage_times[3].first, "Poisson mesh");
  EXPECT_GE(full.depth.size(), 14u) << "COLMAP registered too few of the 16 views";
  EXPECT_EQ(full.failed_views, 0);
  for (const ViewDepthResult& r : full.depth) EXPECT_EQ(r.status, "done") << r.name;
  ASSERT_TRUE(full.fused);
  EXPECT_GT(full.fusion.num_points, 1000);
  ASSERT_TRUE(full.meshed);
  EXPECT_GT(full.mesh.triangles, 100u);
  const std::string fused = JoinPath(job.workspace, "fused.ply");
  const std::string first_cloud = ReadFileText(fused);

  // A rerun skips the depth maps it has and fuses them into the same cloud.
  job.mesh_enabled = false;
  const ReconstructionResult again = RunReconstruction(job);
  ASSERT_EQ(again.depth.size(), full.depth.size());
  for (const ViewDepthResult& r : again.depth) EXPECT_EQ(r.status, "skipped (exists)") << r.name;
  EXPECT_EQ(again.stage_times.size(), 3u);
  EXPECT_FALSE(again.meshed);
  EXPECT_EQ(ReadFileText(fused), first_cloud);

  job.stop_after = "mesh";
  EXPECT_THROW(RunReconstruction(job), Error);
}

}  // namespace
}  // namespace igev::mvs
