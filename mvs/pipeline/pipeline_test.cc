// End-to-end tests of the reconstruction pipeline.
//  * Network-free: the synthetic demo scene's exact depth maps -> fusion -> Poisson mesh, with
//    accuracy bounds against the scene's true surface.
//  * The real COLMAP workspace of ../shared with the fixture (random) weights at a small size:
//    checks that every stage runs and writes the right files, not quality.
//  * Bad input: missing images, wrong image size, empty points3D, a view without sources, a corrupt
//    depth map.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nanoflann.hpp>

#include "fusion/fusion.h"
#include "fusion/meshing.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/colmap_model.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/point_cloud.h"
#include "synthetic/datasets.h"
#include "mvs/pipeline/depth_estimator.h"
#include "mvs/pipeline/depth_outputs.h"
#include "mvs/pipeline/fusion_bridge.h"
#include "mvs/pipeline/mvs_scene.h"
#include "tests/testing.h"

namespace igev::mvs {
namespace {
namespace fs = std::filesystem;

// Nearest-neighbour distances from `query` points to `reference` points.
struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>& pts;
  size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(size_t i, size_t d) const { return pts[i][d]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3, unsigned>;

std::vector<double> NearestDistances(const std::vector<Eigen::Vector3f>& query, const std::vector<Eigen::Vector3f>& ref) {
  CloudAdaptor adaptor{ref};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  std::vector<double> out;
  for (const auto& q : query) {
    unsigned idx;
    float d2;
    tree.knnSearch(q.data(), 1, &idx, &d2);
    out.push_back(std::sqrt(d2));
  }
  return out;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Dense samples of the true surface: the demo's gt_points.ply.
class SyntheticPipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(igev::testing::CreateTestDir("pipeline_demo"));
    synthetic::DemoSceneOptions options;
    options.output_dir = *dir_;
    options.num_views = 8;
    options.width = 320;
    options.height = 240;
    options.camera_effects = false;
    synthetic::GenerateDemoScene(options);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string* dir_;
};
std::string* SyntheticPipeline::dir_ = nullptr;

TEST_F(SyntheticPipeline, GroundTruthDepthFusesOntoTheTrueSurfaceAndMeshes) {
  const std::string& scan = *dir_;
  // The DTU-layout loader reads the demo's cams/pair.txt; the depth maps are the exact ones.
  const MvsScene scene = LoadDtuScene(scan, SceneOptions());
  ASSERT_EQ(scene.views.size(), 8u);
  ASSERT_FALSE(scene.problems.empty());

  // Write the GT depth through the pipeline's own output writer, as the estimator would.
  const std::string out = JoinPath(scan, "igev");
  for (const MvsProblem& p : scene.problems) {
    const MvsView& v = scene.views[p.ref];
    const cv::Mat depth = io::ReadPfm(JoinPath(scan, "depth_gt/" + v.name + ".pfm"));
    const cv::Mat confidence(depth.size(), CV_32FC1, cv::Scalar(1.0f));
    WriteViewOutputs(MakeViewOutputPaths(out, v.name), depth, confidence, v.K, v.world_to_cam, p.depth_min,
                     p.depth_max);
  }
  const fusion::FusionInput input = BuildFusionInputFromOutputs(scene, out, /*use_confidence=*/false);
  ASSERT_EQ(input.views.size(), scene.problems.size());

  fusion::FusionOptions options;
  options.mode = fusion::FusionMode::kFixed;
  options.geo_mask_thres = 2;
  const fusion::FusionSummary summary = fusion::RunFusion(input, options, out);
  const io::PointCloud fused = io::ReadPointCloudPly(JoinPath(out, "fused.ply"));
  ASSERT_EQ(static_cast<int64_t>(fused.size()), summary.num_points);
  ASSERT_GT(fused.size(), 10000u);
  ASSERT_TRUE(fused.HasNormals());
  ASSERT_TRUE(fused.HasColors());

  const io::PointCloud gt = io::ReadPointCloudPly(JoinPath(scan, "gt_points.ply"));
  // Scene scale: the depth range of the first problem.
  const double scale = scene.problems[0].depth_max;
  const std::vector<double> acc = NearestDistances(fused.points, gt.points);
  EXPECT_LT(Median(acc), 0.005 * scale) << "fused points must lie on the true surface";

  const std::string mesh_ply = JoinPath(out, "mesh.ply");
  fusion::MeshingOptions mesh_options;
  mesh_options.depth = 8;
  const fusion::MeshingStats stats = fusion::RunMeshing(JoinPath(out, "fused.ply"), mesh_ply, "", mesh_options);
  EXPECT_GT(stats.triangles, 1000u);
  const io::TriangleMesh mesh = io::ReadTriangleMeshPly(mesh_ply);
  const std::vector<double> mesh_err = NearestDistances(mesh.vertices, gt.points);
  EXPECT_LT(Median(mesh_err), 0.01 * scale) << "mesh vertices must lie near the true surface";
}

TEST_F(SyntheticPipeline, CorruptDepthMapIsSkippedByNameAndOthersFuse) {
  const std::string scan = igev::testing::CreateTestDir("pipeline_corrupt");
  fs::copy(*dir_, scan, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  const MvsScene scene = LoadDtuScene(scan, SceneOptions());
  const std::string out = JoinPath(scan, "igev2");
  for (const MvsProblem& p : scene.problems) {
    const MvsView& v = scene.views[p.ref];
    const cv::Mat depth = io::ReadPfm(JoinPath(scan, "depth_gt/" + v.name + ".pfm"));
    WriteViewOutputs(MakeViewOutputPaths(out, v.name), depth, cv::Mat(depth.size(), CV_32FC1, cv::Scalar(1.0f)), v.K,
                     v.world_to_cam, p.depth_min, p.depth_max);
  }
  // Truncate one depth map.
  const std::string bad = MakeViewOutputPaths(out, scene.views[scene.problems[0].ref].name).depth_pfm;
  fs::resize_file(bad, 40);
  const fusion::FusionInput input = BuildFusionInputFromOutputs(scene, out, false);
  fusion::FusionOptions options;
  options.mode = fusion::FusionMode::kFixed;
  options.geo_mask_thres = 2;
  const fusion::FusionSummary summary = fusion::RunFusion(input, options, out);
  EXPECT_GT(summary.num_points, 1000);
  bool named = false;
  for (const auto& v : summary.views) {
    if (!v.skipped.empty()) named = named || v.skipped.find("00000000") != std::string::npos ||
                                     v.name == fs::path(bad).stem().string();
  }
  EXPECT_TRUE(named) << "the corrupt view must be reported as skipped";
}

// Copies the shared COLMAP workspace (images + sparse) into a writable folder.
std::string CopyStatueWorkspace(const std::string& src, const std::string& name, bool with_images = true) {
  const std::string ws = igev::testing::CreateTestDir(name);
  fs::copy(JoinPath(src, "sparse"), JoinPath(ws, "sparse"), fs::copy_options::recursive);
  if (with_images) fs::copy(JoinPath(src, "images"), JoinPath(ws, "images"), fs::copy_options::recursive);
  return ws;
}

TEST(ColmapScene, RealWorkspaceLoadsWithSourcesAndRanges) {
  IGEV_SHARED_OR_SKIP(ws, "data/colmap-small-statue-dense0");
  const MvsScene scene = LoadColmapScene(ws, SceneOptions());
  EXPECT_EQ(scene.views.size(), 23u);
  EXPECT_EQ(scene.problems.size(), 23u);
  for (const MvsProblem& p : scene.problems) {
    EXPECT_GE(p.sources.size(), 4u);
    EXPECT_LE(p.sources.size(), 10u);
    EXPECT_GT(p.depth_min, 0);
    EXPECT_GT(p.depth_max, p.depth_min);
  }
}

TEST(ColmapScene, MissingImagesAreNamed) {
  IGEV_SHARED_OR_SKIP(src, "data/colmap-small-statue-dense0");
  const std::string ws = CopyStatueWorkspace(src, "statue_noimages", /*with_images=*/false);
  try {
    LoadColmapScene(ws, SceneOptions());
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("DSC_5283.jpg"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

TEST(ColmapScene, ImageOfAnotherSizeThanItsCameraIsNamed) {
  IGEV_SHARED_OR_SKIP(src, "data/colmap-small-statue-dense0");
  const std::string ws = CopyStatueWorkspace(src, "statue_badsize");
  const std::string victim = JoinPath(ws, "images/DSC_5290.jpg");
  cv::Mat img = io::ReadImageRgb(victim);
  cv::Mat small = img(cv::Rect(0, 0, img.cols / 2, img.rows / 2)).clone();
  fs::remove(victim);
  io::WriteImageRgb(victim, small);
  try {
    LoadColmapScene(ws, SceneOptions());
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("DSC_5290.jpg"), std::string::npos) << e.what();
  }
}

TEST(ColmapScene, EmptyPoints3DIsAClearError) {
  IGEV_SHARED_OR_SKIP(src, "data/colmap-small-statue-dense0");
  const std::string ws = CopyStatueWorkspace(src, "statue_nopoints");
  io::SparseModel model = io::ReadSparseModel(JoinPath(ws, "sparse"));
  model.points3D.clear();
  for (auto& [id, im] : model.images)
    for (auto& p : im.points2D) p.point3D_id = io::kInvalidPoint3DId;
  io::WriteSparseModelBinary(JoinPath(ws, "sparse"), model);
  EXPECT_THROW(LoadColmapScene(ws, SceneOptions()), DataError);
}

TEST(ColmapScene, ViewWithoutSourcesIsSkippedWithAWarning) {
  IGEV_SHARED_OR_SKIP(src, "data/colmap-small-statue-dense0");
  const std::string ws = CopyStatueWorkspace(src, "statue_lonely");
  io::SparseModel model = io::ReadSparseModel(JoinPath(ws, "sparse"));
  // Detach image DSC_5300.jpg from every sparse point.
  const io::Image* lonely = model.FindImageByName("DSC_5300.jpg");
  ASSERT_NE(lonely, nullptr);
  const io::image_t lonely_id = lonely->image_id;
  for (auto& [pid, p] : model.points3D) {
    p.track.erase(std::remove_if(p.track.begin(), p.track.end(),
                                 [&](const io::TrackElement& e) { return e.image_id == lonely_id; }),
                  p.track.end());
  }
  for (auto& p : model.images[lonely_id].points2D) p.point3D_id = io::kInvalidPoint3DId;
  io::WriteSparseModelBinary(JoinPath(ws, "sparse"), model);
  const MvsScene scene = LoadColmapScene(ws, SceneOptions());
  EXPECT_EQ(scene.problems.size(), 22u);
  ASSERT_FALSE(scene.warnings.empty());
  EXPECT_NE(scene.warnings[0].find("DSC_5300.jpg"), std::string::npos) << scene.warnings[0];
}

TEST(DepthEstimation, RealWorkspaceWithFixtureWeightsWritesEveryOutputAndResumes) {
  IGEV_SHARED_OR_SKIP(ws, "data/colmap-small-statue-dense0");
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  MvsScene scene = LoadColmapScene(ws, SceneOptions());
  scene.problems.resize(2);  // keep the test short
  DepthEstimatorOptions options;
  options.weights = weights;
  options.iterations = 2;
  options.num_views = 3;
  options.max_image_size = 160;
  const std::string out = igev::testing::CreateTestDir("statue_depth");
  const auto results = RunDepthEstimation(scene, out, options);
  ASSERT_EQ(results.size(), 2u);
  for (const auto& r : results) {
    EXPECT_EQ(r.status, "done");
    EXPECT_EQ(r.iterations_run, 2);  // no adaptive stop: every iteration runs
    EXPECT_EQ(r.width, 160);
    EXPECT_EQ(r.height, 96);  // 1000x658 -> 160x105 -> rounded down to 96
  }
  const ViewOutputPaths paths = MakeViewOutputPaths(out, scene.views[scene.problems[0].ref].name);
  for (const std::string& p : {paths.depth_pfm, paths.confidence_pfm, paths.normal_pfm, paths.cam_txt,
                               paths.depth_png, paths.confidence_png, paths.colmap_depth_bin,
                               paths.colmap_normal_bin}) {
    EXPECT_TRUE(FileExists(p)) << p;
  }
  const cv::Mat depth = io::ReadPfm(paths.depth_pfm);
  EXPECT_EQ(depth.cols, 160);
  EXPECT_EQ(depth.rows, 96);
  const cv::Mat colmap_depth = io::ReadColmapArray(paths.colmap_depth_bin);
  EXPECT_EQ(cv::norm(depth, colmap_depth, cv::NORM_INF), 0.0);
  EXPECT_TRUE(FileExists(JoinPath(out, "pair.txt")));
  EXPECT_TRUE(FileExists(JoinPath(out, "depth_summary.json")));
  // No temporary files left behind.
  for (const auto& entry : fs::recursive_directory_iterator(out)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  }
  // A second run resumes: everything is skipped, and the compute times and iteration counts of the
  // first run stay in the results (and so in the new summary).
  const auto first = RunDepthEstimation(scene, out, [&] {
    DepthEstimatorOptions o = options;
    o.overwrite = true;
    return o;
  }());
  const auto again = RunDepthEstimation(scene, out, options);
  ASSERT_EQ(again.size(), first.size());
  for (size_t i = 0; i < again.size(); ++i) {
    EXPECT_EQ(again[i].status, "skipped (exists)");
    EXPECT_GT(first[i].seconds, 0.0);
    EXPECT_EQ(again[i].seconds, first[i].seconds) << again[i].name;
    EXPECT_EQ(again[i].iterations_run, 2) << again[i].name;
  }
}

// The authors' preprocessing end to end on real images that need resizing (1600x1200 JPEGs to
// 384x288): their depth maps, recorded with the shared random weights, are reproduced. Resizing the
// 8-bit image before the [-1, 1] mapping (instead of after it, as dtu_yao_eval.py does) misses
// them by 2e-4 to 4e-4 relative, mostly at the borders; the authors' order by about 1e-6.
TEST(DepthEstimation, DtuLayoutReproducesTheAuthorsDepthMaps) {
  IGEV_SHARED_OR_SKIP(scan, "fixtures/igev_mvs_e2e/scan");
  IGEV_SHARED_OR_SKIP(expected_dir, "fixtures/igev_mvs_e2e/expected_depth");
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  const MvsScene scene = LoadDtuScene(scan, SceneOptions());
  DepthEstimatorOptions options;
  options.weights = weights;
  options.iterations = 8;
  options.num_views = 5;
  options.width = 384;
  options.height = 288;
  const std::string out = igev::testing::CreateTestDir("e2e_depth");
  const auto results = RunDepthEstimation(scene, out, options);
  ASSERT_EQ(results.size(), 5u);
  for (const ViewDepthResult& r : results) {
    ASSERT_EQ(r.status, "done") << r.name;
    const cv::Mat depth = io::ReadPfm(MakeViewOutputPaths(out, r.name).depth_pfm);
    const cv::Mat expected = io::ReadPfm(JoinPath(expected_dir, r.name + ".pfm"));
    ASSERT_EQ(depth.size(), expected.size()) << r.name;
    cv::Mat relative;
    cv::divide(cv::abs(depth - expected), expected, relative);
    double max_rel = 0;
    cv::minMaxLoc(relative, nullptr, &max_rel);
    EXPECT_LT(max_rel, 3e-5) << r.name << ": the resize order moves the maps by ~3e-4";
    EXPECT_LT(cv::mean(relative)[0], 2e-6) << r.name;
  }
}

TEST(DepthEstimation, MissingWeightsIsAClearError) {
  MvsScene scene;
  DepthEstimatorOptions options;
  options.weights = "/nonexistent/weights.ckpt";
  try {
    RunDepthEstimation(scene, igev::testing::CreateTestDir("noweights"), options);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/weights.ckpt"), std::string::npos);
  }
}

}  // namespace
}  // namespace igev::mvs
